"""Replaces a generated block of a Markdown file: the lines between
`<!-- NAME:begin -->` and `<!-- NAME:end -->`, so a table of a page (the
results page docs/results/README.md, docs/benchmarks.md, docs/results/*.md)
is written from a run's output by the script that reads it, never typed."""


def replace_block(path, name, text):
    begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
    with open(path) as f:
        s = f.read()
    i, j = s.find(begin), s.find(end)
    if i < 0 or j < i:
        raise SystemExit(f"{path}: no block '{name}' ({begin} ... {end})")
    s = s[: i + len(begin)] + "\n" + text.rstrip("\n") + "\n" + s[j:]
    with open(path, "w") as f:
        f.write(s)


def write_or_print(path, name, lines):
    """The generated block `name` of the Markdown file `path` becomes
    `lines`; without a path, they are printed."""
    if path:
        replace_block(path, name, "\n".join(lines))
    else:
        print("\n".join(lines))
