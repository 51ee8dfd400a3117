#!/usr/bin/env python3
"""Prints the options of every `magrec` command, as their --help texts give them, as the markdown
tables of docs/cli.md ("| `--name` | description |"); tests/cli/test_docs_cli.cpp checks that
docs/cli.md holds each row verbatim. Usage: scripts/cli-options-tables.py build/bin/magrec"""
import subprocess, sys

def options(exe, command):
    out = subprocess.run([exe] + ([command] if command else []) + ["--help"], capture_output=True, text=True).stdout
    rows, inside = [], False
    for line in out.splitlines():
        if line.startswith("Options:"):
            inside = True
            continue
        if not inside:
            continue
        if not line.strip():
            break
        if line.startswith("  -"):
            gap = line.find("  ", 2)
            left = line[2:gap] if gap >= 0 else line[2:]
            name = left[left.find("--"):].split(" ")[0].split(",")[0]
            rows.append([name, line[gap:].strip() if gap >= 0 else ""])
        elif rows:
            rows[-1][1] = (rows[-1][1] + " " + line.strip()).strip()
    return [r for r in rows if r[0] != "--help"]

exe = sys.argv[1] if len(sys.argv) > 1 else "build/bin/magrec"
for command in ["", "fit", "batch", "simulate", "propagate", "field", "plot"]:
    print("Options of `magrec%s` (as `--help` prints them):\n" % (" " + command if command else ""))
    print("| option | meaning |\n|---|---|")
    for name, text in options(exe, command):
        print("| `%s` | %s |" % (name, text))
    print()
