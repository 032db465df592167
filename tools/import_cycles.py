#!/usr/bin/env python3
"""Module-level import cycles: every `crate::a::b` / `super::x` path (use lines and inline paths,
outside tests) resolved to its module at depth 1 and depth 2; reports pairs that reference each other."""
import os, re, sys
root = sys.argv[1] if len(sys.argv) > 1 else 'src'
mods = {}
for d, _, fs in os.walk(root):
    for f in fs:
        if f.endswith('.rs'):
            p = os.path.join(d, f)
            rel = os.path.relpath(p, root)[:-3].split(os.sep)
            if rel[-1] in ('mod', 'lib', 'main'): rel = rel[:-1]
            mods[p] = rel
def strip_tests(s):
    i = s.find('#[cfg(test)]')
    return s if i < 0 else s[:i]
edges = {1: set(), 2: set()}
path_re = re.compile(r'\b((?:crate|super)(?:::[A-Za-z_][A-Za-z0-9_]*)+)')
group_re = re.compile(r'\b(crate|super(?:::super)*)((?:::[a-z_][a-z0-9_]*)*)::\{([^;]*?)\}', re.S)
for p, m in mods.items():
    if p.endswith('tests.rs') or 'logger_tests' in p: continue
    s = strip_tests(open(p).read())
    s = re.sub(r'//[^\n]*', '', s)
    paths = []
    for g in group_re.finditer(s):
        base = g.group(1) + g.group(2)
        for item in re.split(r',(?![^{]*\})', g.group(3)):
            item = item.strip().split(' as ')[0]
            if item: paths.append(base + '::' + item.split('::{')[0].replace('{', '').strip())
    paths += path_re.findall(s)
    is_mod_file = p.endswith('mod.rs') or p.endswith('lib.rs')
    for q in paths:
        parts = q.split('::')
        if parts[0] == 'crate':
            tgt = parts[1:]
        else:
            base = list(m) if is_mod_file else list(m[:-1])
            # `super` from a mod.rs is its parent; from a file it is the file's parent module
            k = 0
            while k < len(parts) and parts[k] == 'super':
                k += 1
            base = list(m)
            base = base[:len(base) - k]
            tgt = base + parts[k:]
        for depth in (1, 2):
            a, b = tuple(m[:depth]), tuple(tgt[:depth])
            if len(a) == depth and len(b) == depth and a != b and (depth == 1 or a[0] == b[0]):
                edges[depth].add((a, b))
bad = 0
for depth in (1, 2):
    for (a, b) in sorted(edges[depth]):
        if (b, a) in edges[depth] and a < b:
            print(f"cycle (depth {depth}): {'::'.join(a)} <-> {'::'.join(b)}"); bad += 1
print(f"{bad} cycle(s) among {len(mods)} files")
