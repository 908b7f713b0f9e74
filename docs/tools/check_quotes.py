#!/usr/bin/env python3
"""Checks that the code a docs page quotes is the file it names, so the page
shows what the tests run. A quote is a marker line followed by a fenced block:

    <!-- quote: examples/python/use_it_from.py -->
    ```python
    ...the file's text, whole...
    ```

Usage: check_quotes.py ROOT PAGE [PAGE...]   (paths relative to ROOT)
       check_quotes.py --fix ROOT PAGE...    rewrites the blocks from the files
Exit status 1 when a quoted file is missing, a block differs from its file, a
marker has no block after it, or a page quotes nothing.
"""
import difflib
import pathlib
import re
import sys

MARKER = re.compile(r"^<!-- quote: (\S+) -->\n(```[^\n]*\n)(.*?)^```$", re.M | re.S)
LONE = re.compile(r"^<!-- quote: (\S+) -->$", re.M)


def main(argv):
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
