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


def test_cmake_install_gives_an_importable_package(binary_dir, tmp_path):
    prefix = tmp_path / "prefix"
    r = subprocess.run(["cmake", "--install", str(binary_dir), "--prefix", str(prefix)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    site = prefix / "lib" / "python3" / "dist-packages"
    code = ("import navsafe; print(navsafe.__file__); print(navsafe.config_dir()); "
            "print(navsafe.make_vec(profile='paper', num_envs=2))")
    env = dict(os.environ, PYTHONPATH=str(site))
    env.pop("NAVSAFE_CONFIG_DIR", None)
    r = subprocess.run(["/usr/bin/python3", "-c", code], cwd=tmp_path, env=env,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    where, configs, env_repr = r.stdout.splitlines()
    assert where.startswith(str(site))
    assert configs == str(prefix / "share" / "navsafe" / "configs")
    assert "profile='paper'" in env_repr
