# examples/python/use_it_from.py, which docs/use-it-from.md quotes, runs as
# written from a folder that sees the repository's policies/, and its MCAP
# recording reads back with the official MCAP reader (tests/tools/mcap_reader).
import json
import os
import subprocess
import sys


def test_python_example_runs_and_records(source_dir, binary_dir, tmp_path):
    os.symlink(source_dir / "policies", tmp_path / "policies")
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONPATH=str(binary_dir / "python"))
    r = subprocess.run([sys.executable, str(source_dir / "examples" / "python" / "use_it_from.py"),
                        str(out)], cwd=tmp_path, env=env, capture_output=True, text=True,
                       timeout=240)
    assert r.returncode == 0, r.stderr
    assert "observations (16," in r.stdout
    assert "dz: success" in r.stdout
    for run in ("cautious", "dz"):
        result = json.loads((out / run / "result.json").read_text())
        assert result["episodes"] == 4
    assert not (out / "dz.mcap.partial").exists()
    reader = source_dir / "tests" / "tools" / "mcap_reader"
    assert (reader / "node_modules" / "@mcap" / "core").is_dir(), \
        "run scripts/setup.sh: it installs @mcap/core"
    r = subprocess.run(["node", str(reader / "check_recording.js"), str(out / "dz.mcap"),
                        "--episodes", "4"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
