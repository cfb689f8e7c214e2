#!/usr/bin/env python3
"""Check every relative link (and #anchor) in README.md and docs/**/*.md resolves."""
import re, os, sys, glob, unicodedata
root = sys.argv[1] if len(sys.argv) > 1 else '.'
os.chdir(root)
files = ['README.md'] + sorted(glob.glob('docs/**/*.md', recursive=True))
def slug(h):
    h = re.sub(r'`|\*', '', h.strip()).lower()
    h = ''.join(c for c in h if c.isalnum() or c in ' -_')
    return h.replace(' ', '-')
anchors = {}
def get_anchors(p):
    if p not in anchors:
        seen, a = {}, set()
        inside = False
        for line in open(p, encoding='utf-8'):
            if line.startswith('```'): inside = not inside
            m = None if inside else re.match(r'^#{1,6}\s+(.*)', line)
            if m:
                s = slug(m.group(1)); n = seen.get(s, 0); seen[s] = n + 1
                a.add(s if n == 0 else f'{s}-{n}')
        anchors[p] = a
    return anchors[p]
bad = total = 0
for f in files:
    text = open(f, encoding='utf-8').read()
    text = re.sub(r'```.*?```', '', text, flags=re.S)
    for m in re.finditer(r'\]\(([^)\s]+)\)', text):
        url = m.group(1)
        if re.match(r'^[a-z]+:', url): continue
        total += 1
        path, _, frag = url.partition('#')
        target = os.path.normpath(os.path.join(os.path.dirname(f), path)) if path else f
        if not os.path.exists(target):
            print(f'BROKEN {f}: {url} (no {target})'); bad += 1; continue
        if frag and target.endswith('.md') and frag not in get_anchors(target):
            print(f'BROKEN {f}: {url} (no anchor #{frag} in {target})'); bad += 1
print(f'{total} relative links in {len(files)} files, {bad} broken')
sys.exit(1 if bad else 0)
