"""Helpers of the service tests: the lab instance, pictures, uploads."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from sh_opt.client import synthetic_png
from sh_opt.service import accounts

LAB = json.loads((Path(__file__).resolve().parents[2] / "sh_opt" / "service" / "data"
                  / "lab.json").read_text())

JPEG = b"\xff\xd8\xff\xe0\x00\x10JFIF\x00\x01\x01\x00\x00\x01\x00\x01\x00\x00\xff\xd9"


def png(label: str = "x") -> bytes:
    """A valid PNG whose content depends on ``label``."""
    return synthetic_png(label)


def upload(client: Any, token: str, hunt: int, obj: str, node: str, image: bytes | None = None,
           key: str | None = None, filename: str = "proof.png") -> Any:
    """POST a proof through the in-process client."""
    headers = {"Authorization": f"Bearer {token}"}
    if key:
        headers["Idempotency-Key"] = key
    files = {"image": (filename, image if image is not None else png(f"{hunt}{obj}{node}"),
                       "image/png")}
    return client.post(f"/api/hunts/{hunt}/proofs", data={"object": obj, "node": node},
                       files=files, headers=headers)


def assert_error(resp: Any, status: int, code: str | None = None,
                 field: str | None = None) -> dict[str, Any]:
    """The response is the one error shape with this status (and code, field)."""
    assert resp.status_code == status, resp.text
    body = resp.json()
    assert set(body) == {"error"}, body
    assert set(body["error"]) == {"code", "message", "field"}, body
    assert isinstance(body["error"]["message"], str) and body["error"]["message"]
    if code is not None:
        assert body["error"]["code"] == code, body
    if field is not None:
        assert body["error"]["field"] == field, body
    return body["error"]


def make_token(app, name: str, role: str) -> str:
    """A new API token for ``name`` (created with ``role`` if needed)."""
    with app.state.db.session() as s:
        _, token = accounts.add_token(s, name, role)
    return token


def bearer(token: str) -> dict[str, str]:
    """The Authorization header of a token."""
    return {"Authorization": f"Bearer {token}"}
