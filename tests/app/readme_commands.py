#!/usr/bin/env python3
"""Every command line the documentation shows must parse.

Usage: readme_commands.py STUN_FULL DOC.md [DOC.md ...]
       readme_commands.py --self-test

Reads the fenced code blocks of each Markdown file, joins lines continued
with a backslash, drops comments, and takes every line that runs `stun`.
A concrete line (`stun embed --data city/... --out run.h5`) is parsed as it
is. A synopsis (`stun synth --out DIR [--preset tiny|demo|pitts30k]`) is
expanded into the command lines it stands for: without any optional part,
with every optional part, and once per alternative of each `a|b|c`. Each
is given to the program with STUN_CHECK_COMMAND_LINE=1, which parses and
checks the line (required options, choices, ranges, unknown options) and
runs nothing. Fails listing every line that does not parse, with the
program's message, the file and the line number.
"""

import os
import re
import subprocess
import sys


def code_lines(text):
    """(line number, line) of every line inside a fenced code block, with
    backslash continuations joined onto the first line."""
    out, fenced, pending, start = [], False, "", 0
    for number, line in enumerate(text.splitlines(), 1):
        if line.lstrip().startswith("```"):
            fenced = not fenced
            continue
        if not fenced:
            continue
        if not pending:
            start = number
        if line.rstrip().endswith("\\"):
            pending += line.rstrip()[:-1] + " "
            continue
        out.append((start, pending + line))
        pending = ""
    return out


def stun_command(line, commands=None):
    """The `stun ...` part of a shell line, or None (also when the word after
    `stun` is neither an option nor one of `commands`, as in a table row)."""
    line = re.sub(r"\s#\s.*$", "", line).strip()
    line = re.sub(r"^\$\s+", "", line)
    m = re.match(r"^(?:\S*/)?stun(?:-full)?\s+(.*)$", line)
    if not m:
        return None
    # A pipeline or a chain runs more than stun: keep the stun part.
    rest = re.split(r"\s(?:\||&&|;|>|2>)\s", " " + m.group(1) + " ")[0].strip()
    first = rest.split()[0] if rest.split() else ""
    if commands is not None and not first.startswith("-") and first not in commands:
        return None
    return rest


def command_names(stun):
    """The commands `stun --help` lists."""
    out = subprocess.run([stun, "--help"], capture_output=True, text=True, timeout=60).stdout
    names, listing = set(), False
    for line in out.splitlines():
        if line.strip() == "commands:":
            listing = True
        elif listing and not line.strip():
            break
        elif listing:
            names.add(line.split()[0])
    return names


def parse_groups(text):
    """Splits `a [b [c]] d` into a tree: strings and ('opt', children)."""
    stack = [[]]
    buf = ""
    for ch in text:
        if ch == "[":
            stack[-1].append(buf)
            buf = ""
            stack.append([])
        elif ch == "]" and len(stack) > 1:
            stack[-1].append(buf)
            buf = ""
            group = stack.pop()
            stack[-1].append(("opt", group))
        else:
            buf += ch
    stack[-1].append(buf)
    while len(stack) > 1:  # an unclosed bracket: treat as text
        group = stack.pop()
        stack[-1].extend(group)
    return stack[0]


def render(tree, keep):
    """The text of `tree` with optional groups kept or dropped."""
    out = ""
    for item in tree:
        if isinstance(item, tuple):
            inner = render(item[1], keep)
            # Prose in brackets ("[any stun eval option]") is not a command line.
            if keep and ("--" in inner or not re.search(r"\s", inner.strip())):
                out += inner
        else:
            out += item
    return out


def expansions(command):
    """The concrete command lines a (possibly synopsis) line stands for."""
    lines = []
    for keep in (False, True):
        text = render(parse_groups(command), keep)
        raw = text.split()
        tokens = []
        for t in raw:
            if t == "...":
                # "--model ..." repeats an option shown before: drop both.
                if tokens and tokens[-1].startswith("--"):
                    tokens.pop()
                continue
            tokens.append(t[:-3] if t.endswith("...") else t)
        width = max([len(t.split("|")) for t in tokens] + [1])
        for i in range(width):
            chosen = []
            for t in tokens:
                alternatives = t.split("|")
                chosen.append(alternatives[min(i, len(alternatives) - 1)])
            if chosen not in lines:
                lines.append(chosen)
    return lines


def self_test():
    got = expansions("synth --out DIR [--preset tiny|demo] [--seed S]")
    assert ["synth", "--out", "DIR"] in got, got
    assert ["synth", "--out", "DIR", "--preset", "tiny", "--seed", "S"] in got, got
    assert ["synth", "--out", "DIR", "--preset", "demo", "--seed", "S"] in got, got
    got = expansions("embed --model NAME=CKPT[:mls] [--model ...] --out run.h5")
    assert ["embed", "--model", "NAME=CKPT", "--out", "run.h5"] in got, got
    assert ["embed", "--model", "NAME=CKPT:mls", "--out", "run.h5"] in got, got
    got = expansions("eval r.pickle [--json m.json] [any stun eval option]")
    assert ["eval", "r.pickle", "--json", "m.json"] in got, got
    got = expansions("gui [RUN.h5] [--screenshot DIR [--query Q]]")
    assert ["gui", "RUN.h5", "--screenshot", "DIR", "--query", "Q"] in got, got
    assert stun_command("build/app/stun eval run.h5 --json m.json   # metrics") == \
        "eval run.h5 --json m.json"
    assert stun_command("stun eval run.h5 | head") == "eval run.h5"
    assert stun_command("cmake --build build") is None
    assert stun_command("stun 0.557 / 0.751", {"eval"}) is None
    assert stun_command("stun eval x", {"eval"}) == "eval x"
    lines = code_lines("x\n```\nstun a \\\n  --b c\n```\nstun not-code\n")
    assert lines == [(3, "stun a    --b c")], lines
    print("readme_commands self-test passed")


def main():
    if sys.argv[1:] == ["--self-test"]:
        self_test()
        return 0
    if len(sys.argv) < 3:
        print(__doc__, file=sys.stderr)
        return 2
    stun = sys.argv[1]
    env = dict(os.environ, STUN_CHECK_COMMAND_LINE="1", QT_QPA_PLATFORM="offscreen")
    commands = command_names(stun)
    if not commands:
        print(f"{stun} --help lists no commands")
        return 1
    checked, failures = 0, []
    for doc in sys.argv[2:]:
        with open(doc, encoding="utf-8") as f:
            text = f.read()
        for number, line in code_lines(text):
            command = stun_command(line, commands)
            if command is None:
                continue
            for argv in expansions(command):
                r = subprocess.run([stun] + argv, env=env, capture_output=True, text=True,
                                   timeout=60)
                checked += 1
                if r.returncode != 0:
                    failures.append(f"{doc}:{number}: stun {' '.join(argv)}\n    "
                                    + (r.stderr.strip() or r.stdout.strip()))
    for f in failures:
        print(f)
    print(f"{checked} documented command lines checked, {len(failures)} do not parse")
    if checked == 0:
        print("no `stun` command lines found: the extraction is broken")
        return 1
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
