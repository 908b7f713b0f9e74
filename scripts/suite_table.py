#!/usr/bin/env python3
"""The tables of scripts/suite_report.sh from its result files.

  python3 scripts/suite_table.py OUT

Reads OUT/<label>_<set>/result.json (and floor/result.json beside it) and
OUT/<label>_<set>/table1.md of the symmetric sets; prints Markdown.
"""
import json
import os
import re
import sys


def pct(e):
    return f"{100 * e['value']:.1f}"


def ci(e):
    return f"{100 * e['value']:.1f} [{100 * e['lo']:.1f}, {100 * e['hi']:.1f}]"


def main(out):
    runs = {}
    for name in sorted(os.listdir(out)):
        path = os.path.join(out, name, "result.json")
        if "_" in name and os.path.isfile(path):
            label, set_name = name.split("_", 1)
            with open(path) as f:
                runs.setdefault(set_name, []).append((label, json.load(f), name))
    print("| set | policy | episodes | success % [95 % CI] | collision % | timeout % | d_a | d_c | d_e | floor success % |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for set_name, rows in runs.items():
        for label, r, name in rows:
            d = {c["name"]: c["min_dist_m"]["value"] for c in r["classes"] if c["episodes_present"]}
            floor = os.path.join(out, name, "floor", "result.json")
            fs = "–"
            if os.path.isfile(floor):
                with open(floor) as f:
                    fs = pct(json.load(f)["success_rate"])
            dist = " | ".join(f"{d[k]:.2f}" if k in d else "–" for k in ("adult", "child", "elder"))
            print(f"| {set_name} | {label} | {r['episodes']} | {ci(r['success_rate'])} | "
                  f"{pct(r['collision_rate'])} | {pct(r['timeout_rate'])} | {dist} | {fs} |")
    print()
    print("| set | policy | gap | G m | G_raw m | G − G_raw m [95 % CI] | G_shuffled m | shuffle ratio | success % |")
    print("|---|---|---|---|---|---|---|---|---|")
    row = re.compile(r"^\| (\S+) \| (d_\w+ − d_\w+) \| \d+ \| (\S+) \| (\S+) \| (\S+) \| (\[[^]]*\]) \| (\S+) \| (\S+) \|$")
    for name in sorted(os.listdir(out)):
        table = os.path.join(out, name, "table1.md")
        truth = os.path.join(out, name, "true", "result.json")
        if not (os.path.isfile(table) and os.path.isfile(truth)):
            continue
        label, set_name = name.split("_", 1)
        with open(truth) as f:
            succ = pct(json.load(f)["success_rate"])
        with open(table) as f:
            text = f.read()
        section = text.split("**Semantic excess over the baseline**", 1)
        if len(section) < 2:
            continue
        for line in section[1].splitlines():
            m = row.match(line)
            if m and m.group(2) != "d_elder − d_child":
                print(f"| {set_name} | {label} | {m.group(2)} | {m.group(3)} | {m.group(4)} | "
                      f"{m.group(5)} {m.group(6)} | {m.group(7)} | {m.group(8)} | {succ} |")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
