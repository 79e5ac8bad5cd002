#!/usr/bin/env python3
"""Structure bars of the engine (docs/ARCHITECTURE.md, "Shape of the code"):

  * no function longer than --max-function lines (default 150), counted from the line where its
    signature starts to its closing brace;
  * no source or header longer than --max-file lines (default 800);
  * no include cycle between engine modules (engine/include/polymorph/<module>/ and
    engine/src/<module>/: a file of module X that includes "polymorph/Y/..." is an edge X -> Y).

Prints every violation with its file and line and exits 1 when there is one.
   tests/structure/check_structure.py [--root DIR] [--report]   (--report: the 15 longest functions)
"""
import argparse
import os
import re
import sys

NS_KEYWORDS = re.compile(r'\b(namespace|class|struct|union|enum)\b')
CONTROL = re.compile(r'^\s*(if|for|while|switch|catch|do|else|try)\b')


def strip_code(text):
    """Blanks comments, string and char literals (keeping newlines) so braces can be counted."""
    out = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith('//', i):
            j = text.find('\n', i)
            j = n if j < 0 else j
            out.append(' ' * (j - i))
            i = j
        elif text.startswith('/*', i):
            j = text.find('*/', i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r'[^\n]', ' ', text[i:j]))
            i = j
        elif c == 'R' and text.startswith('R"', i):
            m = re.match(r'R"([^(\s]*)\(', text[i:])
            if not m:
                out.append(c)
                i += 1
                continue
            end = ')' + m.group(1) + '"'
            j = text.find(end, i)
            j = n if j < 0 else j + len(end)
            out.append(re.sub(r'[^\n]', ' ', text[i:j]))
            i = j
        elif c in '"\'':
            # a digit separator (1'000) is not a char literal
            if c == "'" and i > 0 and text[i - 1].isalnum() and i + 1 < n and text[i + 1].isalnum():
                out.append(' ')
                i += 1
                continue
            j = i + 1
            while j < n and text[j] != c and text[j] != '\n':
                j += 2 if text[j] == '\\' else 1
            out.append(' ' * (min(j + 1, n) - i))
            i = j + 1
        else:
            out.append(c)
            i += 1
    return ''.join(out)


def functions(path):
    """(name, first line, last line) of every function body at namespace or class scope."""
    code = strip_code(open(path, encoding='utf-8', errors='replace').read())
    code = re.sub(r'^\s*#.*$', lambda m: ' ' * len(m.group(0)), code, flags=re.M)
    stack = []  # kinds of the open braces: 'scope', 'fn', 'other'
    header_start = 0
    found = []
    line = 1
    line_at = []
    for ch in code:
        line_at.append(line)
        if ch == '\n':
            line += 1
    for i, ch in enumerate(code):
        if ch in ';{}' and (not stack or stack[-1] == 'scope'):
            pass
        if ch == '{':
            if not stack or stack[-1] == 'scope':
                header = code[header_start:i]
                head = header.strip()
                if NS_KEYWORDS.search(head.split('(')[0]) or head.startswith('extern'):
                    stack.append('scope')
                elif ')' in head and not CONTROL.match(head) and '=' not in head.split('(')[0]:
                    first = header_start + (len(header) - len(header.lstrip()))
                    name = re.findall(r'([~\w:]+)\s*\(', head)
                    stack.append(('fn', name[0] if name else '?', line_at[first] if first < len(line_at) else line_at[i]))
                else:
                    stack.append('other')
            else:
                stack.append('other')
            header_start = i + 1
        elif ch == '}':
            if stack:
                top = stack.pop()
                if isinstance(top, tuple):
                    found.append((top[1], top[2], line_at[i]))
            if not stack or stack[-1] == 'scope':
                header_start = i + 1
        elif ch == ';' and (not stack or stack[-1] == 'scope'):
            header_start = i + 1
        elif ch == ':' and (not stack or stack[-1] == 'scope'):
            # access specifiers (public:) end a header; a '::' or an initializer list does not
            before = code[header_start:i].strip()
            if before in ('public', 'private', 'protected'):
                header_start = i + 1
    return found


def engine_files(root):
    for base in ('engine/include', 'engine/src'):
        for dirpath, _, names in os.walk(os.path.join(root, base)):
            for name in sorted(names):
                if name.endswith(('.h', '.cpp')):
                    yield os.path.join(dirpath, name)


def module_of(root, path):
    rel = os.path.relpath(path, root).split(os.sep)
    if rel[:3] == ['engine', 'include', 'polymorph']:
        return rel[3]
    return rel[2]


def cycles(graph):
    """Every module in a cycle, as lists (Tarjan's strongly connected components)."""
    index, low, on, stack, out = {}, {}, set(), [], []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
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

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--root', default=os.path.join(os.path.dirname(__file__), '..', '..'))
    ap.add_argument('--max-function', type=int, default=150)
    ap.add_argument('--max-file', type=int, default=800)
    ap.add_argument('--report', action='store_true')
    args = ap.parse_args()
    root = os.path.abspath(args.root)
    problems = []
    all_fns = []
    graph = {}
    why = {}
    for path in engine_files(root):
        rel = os.path.relpath(path, root)
        with open(path, encoding='utf-8', errors='replace') as f:
            text = f.read()
        n_lines = text.count('\n')
        if n_lines > args.max_file:
            problems.append(f'{rel}: {n_lines} lines (bar: {args.max_file}); split it along its seams')
        for name, first, last in functions(path):
            length = last - first + 1
            all_fns.append((length, rel, first, name))
            if length > args.max_function:
                problems.append(f'{rel}:{first}: {name} is {length} lines (bar: {args.max_function})')
        mod = module_of(root, path)
        for m in re.finditer(r'^\s*#\s*include\s+"polymorph/(\w+)/', text, re.M):
            dep = m.group(1)
            if dep != mod:
                graph.setdefault(mod, set()).add(dep)
                why.setdefault((mod, dep), rel)
    for comp in cycles(graph):
        edges = [f'{a} -> {b} ({why[(a, b)]})' for a in comp for b in comp if (a, b) in why]
        problems.append('include cycle between engine modules ' + ', '.join(comp) + ': ' + '; '.join(edges))
    if args.report:
        for length, rel, first, name in sorted(all_fns, reverse=True)[:15]:
            print(f'{length:5d}  {rel}:{first}  {name}')
    for p in problems:
        print(p)
    if problems:
        print(f'check_structure: {len(problems)} problem(s)')
        return 1
    print('check_structure: engine functions, files and module includes within the bars')
    return 0


if __name__ == '__main__':
    sys.exit(main())
