#!/usr/bin/env python3
"""Checks relative Markdown links (files and #anchors) in README.md, agent/README.md and docs/**.md.

Usage: python3 docs/tools/check_links.py [REPO_ROOT]; exit status 1 when a link is broken.
Anchors follow GitHub's heading slugs."""
import re, os, sys, glob, unicodedata
root = sys.argv[1] if len(sys.argv) > 1 else '.'
os.chdir(root)
files = ['README.md', 'agent/README.md'] + sorted(glob.glob('docs/**/*.md', recursive=True))
def slug(h):
    h = h.strip().lower()
    h = re.sub(r'<[^>]+>', '', h)
    h = re.sub(r'\[([^\]]*)\]\([^)]*\)', r'\1', h)   # link text only
    h = h.replace('`', '')
    out = []
    for ch in h:
        if ch.isalnum() or ch in '-_ ':
            out.append(ch)
        elif unicodedata.category(ch).startswith(('L', 'N')):
            out.append(ch)
    return ''.join(out).replace(' ', '-')
anchors = {}
def get_anchors(path):
    if path in anchors: return anchors[path]
    a = set(); seen = {}
    incode = False
    for line in open(path, encoding='utf-8'):
        if line.startswith('```'): incode = not incode; continue
        if incode: continue
        m = re.match(r'^(#{1,6})\s+(.*?)\s*#*\s*$', line)
        if m:
            s = slug(m.group(2))
            n = seen.get(s, 0); seen[s] = n + 1
            a.add(s if n == 0 else f'{s}-{n}')
    anchors[path] = a
    return a
bad = 0
for f in files:
    if not os.path.exists(f): continue
    incode = False
    for i, line in enumerate(open(f, encoding='utf-8'), 1):
        if line.startswith('```'): incode = not incode; continue
        if incode: continue
        for m in re.finditer(r'\]\(([^)\s]+)\)', line):
            t = m.group(1)
            if re.match(r'^[a-z]+:', t): continue
            path, _, frag = t.partition('#')
            target = os.path.normpath(os.path.join(os.path.dirname(f), path)) if path else f
            if not os.path.exists(target):
                print(f'{f}:{i}: missing file {t}'); bad += 1; continue
            if frag and target.endswith('.md') and frag not in get_anchors(target):
                print(f'{f}:{i}: missing anchor {t}'); bad += 1
print(f'{bad} broken link(s) in {len(files)} files')
sys.exit(1 if bad else 0)
