"""``mjswarm-inspect`` as a user runs it: a subprocess writing JSON and PNG read back."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

CMD = [sys.executable, "-m", "mjswarm.cli.inspect"]


def run(*args, check=True):
    return subprocess.run(CMD + list(args), capture_output=True, text=True, check=check, timeout=120)


def test_inspect_writes_the_documented_record(tmp_path):
    out, png = tmp_path / "ep.json", tmp_path / "ep.png"
    run("--seed", "3", "--steps", "6", "--set", "env.num_agents=3", "--set", "env.reward_type=global",
        "--json", str(out), "--png", str(png), "--beams-of", "1")
    rec = json.loads(out.read_text())
    assert set(rec) == {"layout", "params", "reset", "steps", "physics_resets", "physics_reset_reasons"}
    assert rec["physics_resets"] == 0 and not any(s["physics_reset"] for s in rec["steps"])
    assert set(rec["layout"]) == {"map_size", "agents", "targets", "obstacles"}
    assert rec["params"]["reward_type"] == "global" and rec["params"]["lidar_beams"] == 36
    assert len(rec["reset"]["lidar"]) == 3 and len(rec["reset"]["lidar"][0]) == 108
    assert len(rec["steps"]) == 6
    keys = {"actions", "positions", "lidar", "targets_remaining", "found", "collided", "rewards", "terminated",
            "truncated", "physics_reset"}
    prev = np.array(rec["reset"]["positions"])
    for step in rec["steps"]:
        assert set(step) == keys
        a = np.clip(np.array(step["actions"]), -2, 2)
        pos = np.array(step["positions"])
        moved = np.all(np.isclose(pos, prev + a, atol=1e-4), axis=1)
        stayed = np.all(np.isclose(pos, prev, atol=1e-4), axis=1)
        # A rover moved by its clipped action, or its move was cancelled and it is flagged.
        assert (moved | (stayed & np.array(step["collided"], bool))).all()
        prev = pos
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"


def test_zero_policy_stays_put(tmp_path):
    out = tmp_path / "zero.json"
    run("--seed", "0", "--steps", "3", "--policy", "zero", "--json", str(out))
    rec = json.loads(out.read_text())
    np.testing.assert_allclose(rec["steps"][-1]["positions"], rec["reset"]["positions"], atol=1e-5)


@pytest.mark.parametrize("args,message", [
    (["--set", "env.num_agnets=3"], "did you mean 'env.num_agents'"),
    (["--set", "env.num_agents=0"], "env.num_agents: must be >= 1"),
    (["--beams-of", "9"], "--beams-of must lie in"),
])
def test_bad_input_exits_2_with_a_clear_message(tmp_path, args, message):
    r = run("--json", str(tmp_path / "x.json"), *args, check=False)
    assert r.returncode == 2 and message in r.stderr
    assert not (tmp_path / "x.json").exists()
