# docs/python.md's snippets run as written: each ```python block, in a
# scratch directory that sees the repository's policies/ (as from the
# repository root).
import os
import re
import subprocess
import sys


def python_blocks(md):
    return re.findall(r"```python\n(.*?)```", md, flags=re.S)


def test_python_md_snippets_run(source_dir, binary_dir, tmp_path):
    blocks = python_blocks((source_dir / "docs" / "python.md").read_text())
    runnable = [b for b in blocks if "import navsafe" in b]
    assert runnable, "docs/python.md has a runnable snippet"
    os.symlink(source_dir / "policies", tmp_path / "policies")
    env = dict(os.environ, PYTHONPATH=str(binary_dir / "python"))
    for i, code in enumerate(runnable):
        r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env,
                           capture_output=True, text=True, timeout=240)
        assert r.returncode == 0, f"snippet {i}:\n{code}\n{r.stderr}"
        assert r.stdout.strip()
    # The quick start's evaluation wrote the tool's files.
    for name in ("result.json", "episodes.csv", "table1.md"):
        assert (tmp_path / "eval_dz" / name).exists()


def test_readme_import_line_works(source_dir, binary_dir):
    md = (source_dir / "docs" / "python.md").read_text()
    line = re.search(r"PYTHONPATH=build/python /usr/bin/python3 -c \"(.*?)\"", md)
    assert line
    env = dict(os.environ, PYTHONPATH=str(binary_dir / "python"))
    r = subprocess.run(["/usr/bin/python3", "-c", line.group(1)], env=env, capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "navsafe.VecEnv" in r.stdout
