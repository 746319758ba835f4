#!/usr/bin/env python3
"""Lists the functions longer than a limit (default 80 lines) outside tests.

    scripts/long_functions.py [--limit 80] [paths ...]      (default: src apps python/src eval bench)

How it counts, on clang-formatted code: a definition starts at a line in column 0 (not a
comment, preprocessor line, namespace, class, struct, enum or union) whose signature ends with
"{", and ends at the next line that is exactly "}"; its length is the number of lines from the
signature's first line to that brace, both included. A definition on one line (ending in "}")
is not counted. Functions defined inside a class body
(indented) are not counted. Files named *_test.cc and test_*.h are skipped.
"""
import argparse
import os
import re
import sys

SKIP_START = re.compile(r"^(//|#|namespace\b|class\b|struct\b|enum\b|union\b|template\s*<[^>]*>\s*(class|struct)\b|extern\b|}|$|\s)")


def functions(path):
    lines = open(path, encoding="utf-8", errors="replace").read().split("\n")
    i = 0
    while i < len(lines):
        line = lines[i]
        if SKIP_START.match(line) or line.rstrip().endswith(";"):
            i += 1
            continue
        # The signature may wrap: collect until a line ending in "{" (or a ";" declaration, or
        # a "}" that closes a definition written on one line, which has no body to count).
        j = i
        while j < len(lines) and not lines[j].rstrip().endswith(("{", ";", "}")):
            j += 1
            if j - i > 12:
                break
        if j >= len(lines) or not lines[j].rstrip().endswith("{") or "(" not in " ".join(lines[i:j + 1]):
            i += 1
            continue
        k = j + 1
        while k < len(lines) and lines[k] != "}":
            k += 1
        name = re.sub(r"\s+", " ", " ".join(lines[i:j + 1]))
        yield i + 1, k - i + 1, name[:100]
        i = k + 1


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--limit", type=int, default=80)
    ap.add_argument("paths", nargs="*", default=["src", "apps", "python/src", "eval", "bench"])
    args = ap.parse_args()
    found = []
    for root in args.paths:
        walk = [(os.path.dirname(root), [], [os.path.basename(root)])] if os.path.isfile(root) else os.walk(root)
        for d, _, files in walk:
            for f in files:
                if not f.endswith((".cc", ".h")) or f.endswith("_test.cc") or f.startswith("test_"):
                    continue
                p = os.path.join(d, f)
                for line, n, name in functions(p):
                    if n > args.limit:
                        found.append((n, p, line, name))
    for n, p, line, name in sorted(found, reverse=True):
        print("%4d lines  %s:%d  %s" % (n, p, line, name))
    print("%d functions over %d lines" % (len(found), args.limit))
    return 0


if __name__ == "__main__":
    sys.exit(main())
