#!/usr/bin/env python3
"""Checks that the code a docs page quotes is the file it names, so the page
shows what the tests run. A quote is a marker line followed by a fenced block:

    <!-- quote: examples/python/use_it_from.py -->
    ```python
    ...the file's text, whole...
    ```

Usage: check_quotes.py ROOT PAGE [PAGE...]   (paths relative to ROOT)
       check_quotes.py --fix ROOT PAGE...    rewrites the blocks from the files
       check_quotes.py --self-test           the checker catches what it must
Exit status 1 when a quoted file is missing, a block differs from its file, a
marker has no block after it, or a page quotes nothing.
"""
import difflib
import pathlib
import re
import sys

MARKER = re.compile(r"^<!-- quote: (\S+) -->\n(```[^\n]*\n)(.*?)^```$", re.M | re.S)
LONE = re.compile(r"^<!-- quote: (\S+) -->$", re.M)


def self_test():
    """A stale quote, a missing file and a marker without a block fail; a
    fresh quote passes; --fix makes a stale page fresh."""
    import contextlib
    import io
    import tempfile
    with tempfile.TemporaryDirectory() as d:
        root = pathlib.Path(d)
        (root / "ex.py").write_text("print('new')\n")
        cases = {
            "fresh.md": "<!-- quote: ex.py -->\n```python\nprint('new')\n```\n",
            "stale.md": "<!-- quote: ex.py -->\n```python\nprint('old')\n```\n",
            "missing.md": "<!-- quote: nope.py -->\n```python\n```\n",
            "lone.md": "<!-- quote: ex.py -->\ntext\n",
            "none.md": "no quotes\n",
        }
        for name, text in cases.items():
            (root / name).write_text(text)
        with contextlib.redirect_stdout(io.StringIO()):
            got = {n: main([d, n]) for n in cases}
            main(["--fix", d, "stale.md"])
            fixed = main([d, "stale.md"])
    want = {"fresh.md": 0, "stale.md": 1, "missing.md": 1, "lone.md": 1, "none.md": 1}
    ok = got == want and fixed == 0
    print("self-test", "ok" if ok else f"FAILED: {got} (fixed: {fixed})")
    return 0 if ok else 1


def main(argv):
    if argv == ["--self-test"]:
        return self_test()
    fix = "--fix" in argv
    args = [a for a in argv if a != "--fix"]
    if len(args) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    root = pathlib.Path(args[0])
    bad = 0
    for page in args[1:]:
        path = root / page
        text = path.read_text()
        quotes = list(MARKER.finditer(text))
        if len(quotes) != len(LONE.findall(text)):
            print(f"{page}: a quote marker without a fenced block right after it")
            bad += 1
        if not quotes:
            print(f"{page}: quotes no file")
            bad += 1
        out, last = [], 0
        for m in quotes:
            src = root / m.group(1)
            if not src.is_file():
                print(f"{page}: quotes {m.group(1)}, which does not exist")
                bad += 1
                continue
            want = src.read_text()
            if not want.endswith("\n"):
                want += "\n"
            got = m.group(3)
            if got != want:
                bad += 1
                print(f"{page}: the quote of {m.group(1)} differs from the file:")
                sys.stdout.writelines(difflib.unified_diff(
                    want.splitlines(True), got.splitlines(True), m.group(1), page + " (quote)"))
            out.append(text[last:m.start(3)] + want)
            last = m.end(3)
        out.append(text[last:])
        if fix:
            path.write_text("".join(out))
            print(f"{page}: {len(quotes)} quote(s) rewritten")
        else:
            print(f"{page}: {len(quotes)} quote(s) checked")
    return 1 if bad and not fix else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
