"""The streaming multipart parser and the image header check (no server, no database)."""

from __future__ import annotations

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from sh_opt.service.multipart import MAX_HEADERS, MultipartError, MultipartReader
from sh_opt.service.storage import HEAD_BYTES, could_be_image, image_type

from ._svc import JPEG, png


def _body(parts: list[tuple[str, str | None, bytes]], boundary: str) -> bytes:
    out = []
    for name, filename, value in parts:
        disp = f'form-data; name="{name}"' + (f'; filename="{filename}"' if filename else "")
        ctype = "Content-Type: application/octet-stream\r\n" if filename else ""
        out.append(f"--{boundary}\r\nContent-Disposition: {disp}\r\n{ctype}\r\n".encode()
                   + value + b"\r\n")
    out.append(f"--{boundary}--\r\n".encode())
    return b"".join(out)


def _parse(body: bytes, boundary: bytes, cuts: list[int]) -> list[tuple[str, str | None, bytes]]:
    got: list[list] = []

    def on_part(part):
        got.append([part.name, part.filename, bytearray()])
        return got[-1][2].extend

    reader = MultipartReader(boundary, on_part, lambda: None)
    last = 0
    for c in sorted(set(cuts)) + [len(body)]:
        reader.write(body[last:c])
        last = c
    reader.close()
    return [(n, f, bytes(v)) for n, f, v in got]


def _reference(body: bytes, boundary: bytes) -> list[tuple[str, str | None, bytes]]:
    """The same body through python-multipart's parser (an independent implementation)."""
    from python_multipart.multipart import MultipartParser, parse_options_header

    got: list[list] = []
    hdr = {"field": b"", "headers": {}}

    def on_header_field(d, s, e):
        hdr["field"] += d[s:e]

    def on_header_value(d, s, e):
        hdr["headers"][hdr["field"].lower()] = hdr["headers"].get(hdr["field"].lower(),
                                                                  b"") + d[s:e]

    def on_header_end():
        hdr["field"] = b""

    def on_headers_finished():
        _, opts = parse_options_header(hdr["headers"].get(b"content-disposition", b""))
        fn = opts.get(b"filename")
        got.append([opts[b"name"].decode(), fn.decode() if fn else None, bytearray()])
        hdr["headers"] = {}

    def on_part_data(d, s, e):
        got[-1][2] += d[s:e]

    p = MultipartParser(boundary, {"on_header_field": on_header_field,
                                   "on_header_value": on_header_value,
                                   "on_header_end": on_header_end,
                                   "on_headers_finished": on_headers_finished,
                                   "on_part_data": on_part_data})
    p.write(body)
    p.finalize()
    return [(n, f, bytes(v)) for n, f, v in got]


# data with pieces of delimiters in it: CR, LF, dashes and the boundary's letters
_DATA = st.lists(st.sampled_from([b"\r", b"\n", b"-", b"--", b"\r\n--", b"ab", b"x", b"\0",
                                  b"\xff", b"\r\n\r\n"]), max_size=40).map(b"".join)


@settings(max_examples=300, deadline=None)
@given(parts=st.lists(st.tuples(st.sampled_from(["object", "node", "image", "x y"]),
                                st.sampled_from([None, "proof.png", "a;b.png"]), _DATA),
                      min_size=1, max_size=4),
       boundary=st.sampled_from(["ab", "sh-opt-0123abcd", "----WebKitFormBoundary7MA4"]),
       cuts=st.lists(st.integers(0, 400), max_size=12))
def test_parser_agrees_with_python_multipart_however_the_body_is_chunked(parts, boundary,
                                                                          cuts):
    """Random parts whose data holds CR, LF, dashes and delimiter prefixes, cut into random
    chunks: the parts (name, filename, bytes) are those python-multipart finds in the whole
    body, and those the body was built from. (Data never holds CRLF--boundary: the sender
    picks a boundary that does not occur, RFC 2046 5.1.1.)"""
    assume(all(f"\r\n--{boundary}".encode() not in v for _, _, v in parts))  # RFC 2046
    body = _body(parts, boundary)
    cuts = [c for c in cuts if c <= len(body)]
    ours = _parse(body, boundary.encode(), cuts)
    assert ours == _reference(body, boundary.encode())
    assert ours == [(n, f, v) for n, f, v in parts]


def test_parser_streams_part_data_before_the_part_ends():
    """A large part reaches its sink chunk by chunk, keeping back only a possible delimiter
    prefix: the caller can refuse it after the first chunk."""
    seen = []
    reader = MultipartReader(b"bnd", lambda part: seen.append, lambda: None)
    reader.write(b'--bnd\r\nContent-Disposition: form-data; name="image"\r\n\r\n')
    reader.write(b"A" * 1000)
    assert sum(map(len, seen)) == 1000 - (len(b"\r\n--bnd") - 1)
    reader.write(b"\r\n--bnd--\r\n")
    reader.close()
    assert b"".join(seen) == b"A" * 1000


@pytest.mark.parametrize("body, message", [
    (b'--bnd\r\nContent-Disposition: form-data; name="a"\r\n\r\nvalue', "ended before"),
    (b"no delimiter at all" * 100, "no multipart delimiter"),
    (b"--bnd\r\nContent-Disposition: attachment\r\n\r\nv\r\n--bnd--", "form-data"),
    (b"--bnd\r\nno colon here\r\n\r\nv\r\n--bnd--", "malformed part header"),
    (b"--bndXY", "not followed by CRLF"),
    (b"--bnd\r\nX-Long: " + b"h" * (MAX_HEADERS + 10), "headers are longer"),
])
def test_malformed_bodies_are_refused_with_what_is_wrong(body, message):
    """Each malformed body raises MultipartError naming its fault."""
    reader = MultipartReader(b"bnd", lambda part: (lambda d: None), lambda: None)
    with pytest.raises(MultipartError, match=message):
        reader.write(body)
        reader.close()


@pytest.mark.parametrize("head, kind", [
    (png("a"), "png"),
    (JPEG, "jpeg"),
    (b"\x89PNG\r\n\x1a\n" + b"\0" * 8, None),           # signature, but no IHDR chunk
    (b"\x89PNG\r\n\x1a\n\x00\x00\x00\x0dIDAT", None),   # another chunk first
    (b"\xff\xd8\xff\x00" + b"\0" * 12, None),           # SOI, but no marker after it
    (b"GIF89a" + b"\0" * 10, None),
    (b"\x89PNG", None),                                   # shorter than a header
])
def test_image_type_reads_the_header_not_only_the_magic(head, kind):
    """PNG needs its signature and IHDR; JPEG its SOI and a marker byte."""
    assert image_type(head[:HEAD_BYTES]) == kind


def test_could_be_image_refuses_as_soon_as_a_byte_is_wrong():
    """Every prefix of a real PNG or JPEG header may still be an image; the first wrong byte
    is refused at once (the upload's 415 after the first chunk)."""
    for good in (png("b"), JPEG):
        assert all(could_be_image(good[:n]) for n in range(HEAD_BYTES + 1))
    assert not could_be_image(b"\x89PNX")
    assert not could_be_image(b"\xff\xd8\xff\x10")
    assert not could_be_image(b"#!")
