"""``import sh_opt`` and the robot client stay light: none of the service's dependencies."""

from __future__ import annotations

import json
import subprocess
import sys

HEAVY = ("fastapi", "starlette", "uvicorn", "sqlalchemy", "alembic", "argon2", "psycopg",
         "httpx", "multipart", "python_multipart", "jinja2")


def test_import_sh_opt_and_client_do_not_load_the_service_extra():
    code = ("import json, sys, sh_opt, sh_opt.client, sh_opt.cli; "
            "print(json.dumps(sorted({m.split('.')[0] for m in sys.modules})))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300, check=True)
    loaded = set(json.loads(out.stdout))
    assert "sh_opt" in loaded
    assert not loaded & set(HEAVY), loaded & set(HEAVY)
