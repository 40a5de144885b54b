#!/usr/bin/env python3
"""Finds import circles between the files of each crate: file A names `crate::b` (or
`super::b`) and file B names A back, directly or around a longer loop. A circle inside a
crate is a split made for line count rather than along the data's path; CI fails on one.

Usage: scripts/check_circles.py [ROOT]   (exit 1 and the circles when there are any)

How a file's names are read: every `crate::x::y` and `super::x` path outside comments and
strings, resolved to the deepest module file it reaches (`x/y.rs`, `x/y/mod.rs`, `x.rs`,
`x/mod.rs`); `mod` declarations and a crate's `lib.rs`/`main.rs` (which only declare and
hand names on) draw no arrow.
"""

import os
import re
import sys

PATH = re.compile(r"\b(crate|super)((?:::[A-Za-z_][A-Za-z0-9_]*)+|::\{)")
USE_GROUP = re.compile(r"\b(crate|super)::\{([^}]*)\}", re.S)


def strip(code):
    """The code without comments, strings and char literals (kept line count)."""
    out, i, n = [], 0, len(code)
    while i < n:
        c = code[i]
        if code.startswith("//", i):
            j = code.find("\n", i)
            i = n if j < 0 else j
        elif code.startswith("/*", i):
            j = code.find("*/", i + 2)
            i = n if j < 0 else j + 2
        elif c == '"' or code.startswith('r"', i) or code.startswith("r#", i):
            m = re.match(r'r(#*)"', code[i:])
            if m:
                end = '"' + m.group(1)
                j = code.find(end, i + len(m.group(0)))
                i = n if j < 0 else j + len(end)
            else:
                j = i + 1
                while j < n and code[j] != '"':
                    j += 2 if code[j] == "\\" else 1
                i = j + 1
            out.append('""')
        elif c == "'" and re.match(r"'(\\.|[^\\'])'", code[i:]):
            i += len(re.match(r"'(\\.|[^\\'])'", code[i:]).group(0))
        else:
            out.append(c)
            i += 1
    return "".join(out)


def module_of(src, path):
    """The module path of a file: src/a/b.rs and src/a/b/mod.rs -> ['a', 'b']."""
    rel = os.path.relpath(path, src)[:-3].split(os.sep)
    if rel[-1] == "mod":
        rel = rel[:-1]
    if rel in (["lib"], ["main"]):
        return []
    return rel


def file_of(modules, parts):
    """The deepest known module file among the prefixes of `parts`."""
    for k in range(len(parts), 0, -1):
        f = modules.get(tuple(parts[:k]))
        if f:
            return f
    return None


def crate_graph(src):
    files = []
    for d, _, names in os.walk(src):
        files += [os.path.join(d, f) for f in names if f.endswith(".rs")]
    modules = {tuple(module_of(src, f)): f for f in files}
    roots = {modules.get(()), None}
    graph = {}
    for f in files:
        if f in roots:
            continue
        here = module_of(src, f)
        code = strip(open(f, encoding="utf-8").read())
        targets = set()

        def add(kind, rest):
            base = [] if kind == "crate" else here[:-1]
            parts = base + [p for p in rest.split("::") if p and p != "self"]
            while parts and parts[0] == "super":
                parts = parts[1:]
            t = file_of(modules, parts)
            if t and t != f and t not in roots:
                targets.add(t)

        for m in USE_GROUP.finditer(code):
            for item in re.split(r",", m.group(2)):
                name = item.strip().split(" as ")[0].strip()
                if name:
                    add(m.group(1), "::" + name.replace(" ", ""))
        for m in PATH.finditer(code):
            if m.group(2) != "::{":
                add(m.group(1), m.group(2))
        graph[f] = targets
    return graph


def circles(graph):
    """Strongly connected components of more than one file (Tarjan)."""
    index, low, on, stack, out, counter = {}, {}, set(), [], [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def main():
    root = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(
        os.path.dirname(os.path.abspath(__file__)))
    found, crates = [], 0
    for d, dirs, _ in os.walk(root):
        dirs[:] = [x for x in dirs if x not in ("target", ".git", ".venv", "node_modules")]
        if os.path.basename(d) == "src" and os.path.exists(os.path.join(d, "..", "Cargo.toml")):
            crates += 1
            g = crate_graph(d)
            for c in circles(g):
                found.append([os.path.relpath(f, root) for f in c])
                for f in c:
                    ties = sorted(os.path.relpath(t, root) for t in g[f] if t in c)
                    print(f"  {os.path.relpath(f, root)} -> {', '.join(ties)}")
    for c in found:
        print("circle:", " <-> ".join(c))
    print(f"check_circles: {crates} crates, {len(found)} circles")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
