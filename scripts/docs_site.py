#!/usr/bin/env python3
"""The user guide as an HTML site, built from the repository's Markdown.

Usage: docs_site.py --src REPO --out DIR

Converts README.md (the site's index.html), CHANGELOG.md and every
docs/**/*.md (a folder's README.md becomes its index.html) with
python3-markdown, and copies the files the pages link to inside docs/
(images, the results' .csv and .tex). Links between pages are rewritten
from .md to .html; a link to a file outside the site (a source file, a
script) becomes plain code text, since an installed guide has no source
tree beside it. Heading anchors follow GitHub's rule (slug()), so the same
#anchor works on a code host and in the installed guide.

The functions below are also what tests/app/docs_links.py checks links with.
"""

import argparse
import html
import os
import re
import shutil
import sys

PAGES_GLOB = ("README.md", "CHANGELOG.md", "docs")

STYLE = """
body { font: 15px/1.55 "DejaVu Sans", sans-serif; color: #1f2328; margin: 0; }
header { background: #24364b; color: #fff; padding: 10px 24px; }
header a { color: #fff; text-decoration: none; margin-right: 18px; }
main { max-width: 980px; margin: 0 auto; padding: 8px 24px 48px; }
h1, h2, h3 { line-height: 1.25; } h2 { border-bottom: 1px solid #d8dee4; padding-bottom: 4px; }
code, pre { font-family: "DejaVu Sans Mono", monospace; font-size: 13px; }
pre { background: #f6f8fa; padding: 10px 12px; overflow-x: auto; border-radius: 4px; }
:not(pre) > code { background: #eff1f3; padding: 1px 4px; border-radius: 3px; }
table { border-collapse: collapse; margin: 10px 0; display: block; overflow-x: auto; }
th, td { border: 1px solid #d0d7de; padding: 4px 9px; text-align: left; }
tr:nth-child(even) td { background: #f6f8fa; }
img { max-width: 100%; border: 1px solid #d0d7de; }
"""


def slug(heading):
    """GitHub's anchor for a heading: lower case, every character that is not
    a letter, digit, space, hyphen or underscore dropped, spaces made hyphens."""
    text = re.sub(r"<[^>]+>", "", heading)  # inline HTML
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", text)  # links: their text
    text = text.replace("`", "").replace("*", "").strip().lower()
    text = re.sub(r"[^\w\- ]", "", text, flags=re.UNICODE)
    return text.replace(" ", "-")


def headings(text):
    """The anchors of a Markdown text's headings (outside code blocks), with
    GitHub's -1, -2 suffixes for repeated ones."""
    anchors, seen, fenced = set(), {}, False
    for line in text.splitlines():
        if line.lstrip().startswith("```"):
            fenced = not fenced
            continue
        m = None if fenced else re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if not m:
            continue
        base = slug(m.group(1))
        n = seen.get(base, 0)
        seen[base] = n + 1
        anchors.add(base if n == 0 else f"{base}-{n}")
    return anchors


LINK = re.compile(r"(!?)\[((?:[^\[\]]|\[[^\]]*\])*)\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
IMG_TAG = re.compile(r"<img\s[^>]*src=\"([^\"]+)\"", re.IGNORECASE)


def links(text):
    """(line number, is image, target) of every Markdown link and image and
    every <img src> outside code blocks and inline code."""
    out, fenced = [], False
    for number, line in enumerate(text.splitlines(), 1):
        if line.lstrip().startswith("```"):
            fenced = not fenced
            continue
        if fenced:
            continue
        bare = re.sub(r"`[^`]*`", "``", line)
        for m in LINK.finditer(bare):
            out.append((number, m.group(1) == "!", m.group(3)))
        for m in IMG_TAG.finditer(bare):
            out.append((number, True, m.group(1)))
    return out


def is_external(target):
    return re.match(r"^[a-z][a-z0-9+.-]*:", target, re.IGNORECASE) is not None


def pages(src):
    """Every Markdown page of the site, as paths relative to `src`."""
    out = []
    for name in PAGES_GLOB:
        path = os.path.join(src, name)
        if os.path.isfile(path):
            out.append(name)
        elif os.path.isdir(path):
            for root, _, files in os.walk(path):
                for f in sorted(files):
                    if f.endswith(".md"):
                        out.append(os.path.relpath(os.path.join(root, f), src))
    return sorted(out)


def html_name(page):
    """docs/gui/README.md -> docs/gui/index.html; README.md -> index.html."""
    head, tail = os.path.split(page)
    return os.path.join(head, "index.html" if tail == "README.md" else tail[:-3] + ".html")


def in_site(rel):
    """Whether a repository path is part of the site: the pages and what
    docs/ holds."""
    return rel in ("README.md", "CHANGELOG.md") or rel.startswith("docs" + os.sep) or rel == "docs"


def rewrite(page, target):
    """A link of `page` as the site has it, or None when it points outside
    the site (shown as text)."""
    if is_external(target) or target.startswith("#"):
        return target
    path, _, anchor = target.partition("#")
    rel = os.path.normpath(os.path.join(os.path.dirname(page), path))
    if not in_site(rel):
        return None
    if rel.endswith(".md"):
        rel = html_name(rel)
    elif os.path.splitext(rel)[1] == "":  # a folder: its index
        rel = os.path.join(rel, "index.html")
    out = os.path.relpath(rel, os.path.dirname(page) or ".")
    return out + ("#" + anchor if anchor else "")


def convert(page, text):
    import markdown  # python3-markdown

    def link(m):
        bang, label, target = m.group(1), m.group(2), m.group(3)
        new = rewrite(page, target)
        if new is None:
            return label if label.startswith("`") else f"`{label}`"
        return f"{bang}[{label}]({new})"

    fenced, lines = False, []
    for line in text.splitlines():
        if line.lstrip().startswith("```"):
            fenced = not fenced
        lines.append(line if fenced or line.lstrip().startswith("```") else LINK.sub(link, line))
    md = markdown.Markdown(extensions=["tables", "fenced_code", "toc", "sane_lists"],
                           extension_configs={"toc": {"slugify": lambda t, sep: slug(t)}})
    body = md.convert("\n".join(lines) + "\n")
    title = next((l.lstrip("# ").strip() for l in text.splitlines() if l.startswith("# ")),
                 "STUN Studio")
    up = os.path.relpath(".", os.path.dirname(page) or ".")
    nav = (f'<a href="{up}/index.html">STUN Studio</a>'
           f'<a href="{up}/docs/index.html">User guide</a>'
           f'<a href="{up}/docs/commands/index.html">Commands</a>'
           f'<a href="{up}/docs/gui/index.html">Desktop application</a>'
           f'<a href="{up}/docs/metrics.html">Metrics</a>')
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)} - STUN Studio</title><style>{STYLE}</style></head>"
            f"<body><header>{nav}</header><main>\n{body}\n</main></body></html>\n")


def build(src, out):
    if os.path.isdir(out):
        shutil.rmtree(out)
    copied = set()
    for page in pages(src):
        with open(os.path.join(src, page), encoding="utf-8") as f:
            text = f.read()
        dest = os.path.join(out, html_name(page))
        os.makedirs(os.path.dirname(dest), exist_ok=True)
        with open(dest, "w", encoding="utf-8") as f:
            f.write(convert(page, text))
        for _, _, target in links(text):
            if is_external(target) or target.startswith("#"):
                continue
            rel = os.path.normpath(os.path.join(os.path.dirname(page), target.partition("#")[0]))
            if in_site(rel) and not rel.endswith(".md") and os.path.isfile(os.path.join(src, rel)):
                copied.add(rel)
    for rel in sorted(copied):
        os.makedirs(os.path.dirname(os.path.join(out, rel)), exist_ok=True)
        shutil.copyfile(os.path.join(src, rel), os.path.join(out, rel))
    return len(pages(src)), len(copied)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--src", required=True, help="the repository")
    p.add_argument("--out", required=True, help="the site's folder (replaced)")
    a = p.parse_args()
    n_pages, n_files = build(a.src, a.out)
    print(f"docs_site: {n_pages} pages and {n_files} linked files in {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
