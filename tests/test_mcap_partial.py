"""Partial MCAP files (issue #11): whatever a killed writer left, read_mcap_messages yields the
messages written so far - including those of a chunk whose length was never filled in (0xFFFF...)
- and never raises."""

from __future__ import annotations

import struct
from pathlib import Path

from mjswarm.record.mcap_log import read_mcap_messages, write_episodes_mcap
from tests.test_record_mcap import _records


def _chunks(data: bytes) -> list[int]:
    at, out = 8, []
    while at + 9 <= len(data):
        op, length = data[at], struct.unpack_from("<Q", data, at + 1)[0]
        if op == 0x06:
            out.append(at)
        at += 9 + length
    return out


def test_every_partial_file_is_readable(tmp_path: Path):
    full = tmp_path / "full.mcap"
    write_episodes_mcap(_records(), full)
    data = full.read_bytes()
    messages = list(read_mcap_messages(full))
    chunks = _chunks(data)
    assert messages and chunks
    part = tmp_path / "part.mcap"
    for cut in range(8, len(data), max(1, len(data) // 97)):
        for open_chunk in (False, True):
            buf = bytearray(data[:cut])
            if open_chunk:  # the chunk in progress still has the writer's placeholder length
                start = max([c for c in chunks if c + 9 <= cut], default=None)
                if start is None:
                    continue
                buf[start + 1:start + 9] = b"\xff" * 8
            part.write_bytes(bytes(buf))
            got = list(read_mcap_messages(part))  # never raises
            assert got == messages[:len(got)], cut
    # a file cut in the middle of its last, unfinished chunk keeps that chunk's complete messages
    last = chunks[-1]
    buf = bytearray(data[: (last + len(data)) // 2])
    buf[last + 1:last + 9] = b"\xff" * 8
    part.write_bytes(bytes(buf))
    part.with_name("upto.mcap").write_bytes(data[:last])
    assert len(list(read_mcap_messages(part))) > len(list(read_mcap_messages(part.with_name("upto.mcap"))))
