#!/usr/bin/env python3
"""Option cases generated from the option definitions, not listed by hand.

Not part of the product: ctest's fuzz/options runs it. It asks stun-full
for every command's options (STUN_LIST_OPTIONS=1: name, kind, range,
choices, required), builds for each command a valid command line (its
required positionals and options filled with values their definitions
allow) and then, one change at a time:

- for every integer and real option: NaN, infinities, hex, trailing junk, an
  empty value, a fraction for an integer, numbers too large for the type,
  -1, 0, and the range's own ends and the values just outside them;
- for every option with choices (and every positional with choices): each
  choice, and a value that is none of them;
- for every command: each option other commands have and it does not (an
  option given in vain), and an option no command has.

Every line goes to stun-full in one batch (STUN_CHECK_COMMAND_LINES): each
is parsed and checked as `stun` would, and nothing runs. A value the
definition allows must be accepted; every other must be refused with a
message that names the option (or positional) and the value.

  option_cases.py --stun-full BUILD/app/stun-full [--work DIR]
"""

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile

INT_MAX = 2**63 - 1


def options_of(stun_full):
    out = subprocess.run([stun_full], env=dict(os.environ, STUN_LIST_OPTIONS="1"),
                         stdout=subprocess.PIPE, check=True).stdout.decode()
    return [json.loads(line) for line in out.splitlines() if line.strip()]


def allowed_value(o):
    """A value the option's definition allows."""
    if o["choices"]:
        return o["choices"][0]
    if o["kind"] in ("integer", "real"):
        lo = o["min"] if o["min"] is not None else 1
        return str(int(lo)) if o["kind"] == "integer" else repr(float(lo))
    return "x"


def base_line(command, opts):
    """A command line its definitions accept: required positionals and options filled."""
    line = [command]
    for o in opts:
        if o["kind"] == "positional" and o["required"]:
            line.append(allowed_value(o))
    for o in opts:
        if o["kind"] != "positional" and o["required"]:
            line += [o["option"], allowed_value(o)]
    return line


def in_range(o, v):
    if not math.isfinite(v):
        return False
    if o["kind"] == "integer" and (v != int(v) or abs(v) > INT_MAX):
        return False
    return (o["min"] is None or v >= o["min"]) and (o["max"] is None or v <= o["max"])


def number_cases(o):
    """(text, accepted?) for a numeric option."""
    integral = o["kind"] == "integer"
    cases = [("nan", False), ("NaN", False), ("inf", False), ("-inf", False), ("0x10", False),
             ("12abc", False), ("", False), ("1,5", False), (" 3", False),
             ("99999999999999999999", False) if integral else ("1e400", False)]
    if integral:
        cases += [("1.5", False), ("1e3", False)]
    for v in (-1, 0, 1e300 if not integral else 10**12):
        cases.append((str(v) if integral else repr(float(v)), in_range(o, float(v))))
    for end in (o["min"], o["max"]):
        if end is None:
            continue
        text = str(int(end)) if integral else repr(float(end))
        cases.append((text, in_range(o, float(end))))
        step = 1 if integral else max(abs(end) * 1e-6, 1e-9)
        for outside in ((end - step) if end == o["min"] else (end + step),):
            text = str(int(outside)) if integral else repr(float(outside))
            cases.append((text, in_range(o, float(text))))
    return cases


def with_option(base, o, value):
    """The base line with option `o` set to `value` (replacing a required one's)."""
    line = list(base)
    if o["option"] in line:
        i = line.index(o["option"])
        line[i + 1] = value
        return line
    return line + [o["option"], value]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--stun-full", required=True)
    ap.add_argument("--work", default=None)
    args = ap.parse_args()
    opts = options_of(args.stun_full)
    commands = sorted({o["command"] for o in opts if o["command"]})
    by_command = {c: [o for o in opts if o["command"] == c] for c in commands}
    globals_ = [o for o in opts if o["command"] == ""]
    cases = []  # (argv, accepted?, what the message must name, the value)

    for command in commands:
        own = by_command[command]
        base = base_line(command, own)
        cases.append((base, True, None, None))
        for o in own + globals_:
            if o["kind"] in ("integer", "real"):
                for text, ok in number_cases(o):
                    cases.append((with_option(base, o, text), ok, o["option"], text))
            if o["choices"]:
                for choice in o["choices"]:
                    if o["kind"] == "positional":
                        line = list(base)
                        line[1 + [p for p in own if p["kind"] == "positional"].index(o)] = choice
                    else:
                        line = with_option(base, o, choice)
                    cases.append((line, True, None, None))
                if o["kind"] == "positional":
                    line = list(base)
                    line[1 + [p for p in own if p["kind"] == "positional"].index(o)] = "bogus"
                else:
                    line = with_option(base, o, "bogus")
                cases.append((line, False, o["option"], "bogus"))
        names = {o["option"] for o in own} | {o["option"] for o in globals_}
        others = sorted({o["option"] for c in commands if c != command for o in by_command[c]
                         if o["kind"] != "positional" and o["option"] not in names})
        for name in others:
            kind = next(o["kind"] for c in commands for o in by_command[c] if o["option"] == name)
            cases.append((base + ([name] if kind == "flag" else [name, "1"]), False, name, None))
        cases.append((base + ["--no-such-option", "1"], False, "--no-such-option", None))

    with tempfile.NamedTemporaryFile("w", suffix=".jsonl", delete=False,
                                     dir=args.work) as f:
        for argv, _, _, _ in cases:
            f.write(json.dumps(argv) + "\n")
        batch = f.name
    try:
        out = subprocess.run([args.stun_full], env=dict(os.environ, STUN_CHECK_COMMAND_LINES=batch),
                             stdout=subprocess.PIPE, check=True).stdout.decode().splitlines()
    finally:
        os.unlink(batch)
    if len(out) != len(cases):
        print("FAIL %d answers for %d command lines" % (len(out), len(cases)))
        return 1
    failures = []
    for (argv, ok, name, value), answer in zip(cases, out):
        a = json.loads(answer)
        line = "stun " + " ".join(json.dumps(x) if (not x or " " in x) else x for x in argv)
        if a["ok"] != ok:
            failures.append("%s: %s, expected %s%s" % (
                line, "accepted" if a["ok"] else "refused", "accepted" if ok else "refused",
                "" if a["ok"] else " (" + a["message"] + ")"))
        elif not ok and name and name not in a["message"]:
            failures.append("%s: the message does not name %s: %s" % (line, name, a["message"]))
        elif not ok and value and ("'" + value + "'") not in a["message"]:
            failures.append("%s: the message does not show the value: %s" % (line, a["message"]))
    numeric = sum(1 for o in opts if o["kind"] in ("integer", "real"))
    print("option cases: %d commands, %d numeric options, %d command lines; %d problems" %
          (len(commands), numeric, len(cases), len(failures)))
    for m in failures:
        print("FAIL " + m)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
