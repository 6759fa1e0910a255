#!/usr/bin/env python3
"""The documentation stands on its own and every link in it holds.

Usage: docs_links.py REPO [--site DIR]
       docs_links.py --self-test

For README.md, CHANGELOG.md and every docs/**/*.md:
- every relative link and image names a file or folder of the repository;
- every #anchor names a heading of its page (GitHub's anchor rule);
- no page, and no source, script or build file, refers to a path outside the
  repository (the planning folder "shared/", an absolute /work, /tmp or
  /root path);
- README.md stays a short user's page (at most 260 lines).
With --site, the HTML user guide built from them (scripts/docs_site.py)
holds every page and every image the pages name.
Fails listing every problem with its file and line.
"""

import os
import re
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "scripts"))
import docs_site  # noqa: E402

README_MAX_LINES = 260
# A path outside the repository, as code or docs might cite one.
OUTSIDE = re.compile(r"(?<![\w.])(?:\.\./)+shared/|(?<![\w/])shared/spec|"
                     r"(?<![\w.~])/(?:work|root|home)/\w")
SOURCE_DIRS = ("app", "core", "ui", "tests", "bench", "scripts", "resources", "cmake", "docs",
               ".ci")
SOURCE_EXT = (".h", ".cpp", ".py", ".sh", ".txt", ".cmake", ".md", ".def", ".xml", ".desktop",
              ".qrc", ".html", ".qss", "")


def check_page(repo, page, text):
    problems = []
    anchors_of = {}

    def anchors(rel):
        if rel not in anchors_of:
            with open(os.path.join(repo, rel), encoding="utf-8") as f:
                anchors_of[rel] = docs_site.headings(f.read())
        return anchors_of[rel]

    for number, image, target in docs_site.links(text):
        if docs_site.is_external(target):
            if target.startswith("file:"):
                problems.append(f"{page}:{number}: a file: link ({target})")
            continue
        path, _, anchor = target.partition("#")
        rel = os.path.normpath(os.path.join(os.path.dirname(page), path)) if path else page
        where = os.path.join(repo, rel)
        if rel.startswith(".."):
            problems.append(f"{page}:{number}: {target} leaves the repository")
            continue
        if not os.path.exists(where):
            problems.append(f"{page}:{number}: {'image' if image else 'link'} {target}: "
                            f"{rel} does not exist")
            continue
        if image and not os.path.isfile(where):
            problems.append(f"{page}:{number}: image {target} is not a file")
        if anchor and rel.endswith(".md") and anchor not in anchors(rel):
            problems.append(f"{page}:{number}: {target}: no heading '#{anchor}' in {rel}")
    return problems


def outside_references(repo):
    problems = []
    for top in SOURCE_DIRS + ("",):
        base = os.path.join(repo, top)
        if top and not os.path.isdir(base):
            continue
        walker = os.walk(base) if top else [(repo, [], os.listdir(repo))]
        for root, dirs, files in walker:
            dirs[:] = [d for d in dirs if not d.startswith("build") and d != "__pycache__"]
            for f in files:
                path = os.path.join(root, f)
                if not os.path.isfile(path) or os.path.splitext(f)[1] not in SOURCE_EXT:
                    continue
                if os.path.abspath(path) == os.path.abspath(__file__):
                    continue  # this file names the patterns it looks for
                try:
                    with open(path, encoding="utf-8") as fh:
                        lines = fh.read().splitlines()
                except (UnicodeDecodeError, OSError):
                    continue
                for number, line in enumerate(lines, 1):
                    if OUTSIDE.search(line):
                        problems.append(f"{os.path.relpath(path, repo)}:{number}: refers to a "
                                        f"path outside the repository: {line.strip()[:100]}")
    return problems


def check_site(repo, site):
    problems = []
    for page in docs_site.pages(repo):
        built = os.path.join(site, docs_site.html_name(page))
        if not os.path.isfile(built):
            problems.append(f"{site}: no {docs_site.html_name(page)} for {page}")
            continue
        with open(built, encoding="utf-8") as f:
            body = f.read()
        for src in re.findall(r"<img[^>]*src=\"([^\"]+)\"", body):
            if not docs_site.is_external(src) and not os.path.isfile(
                    os.path.join(os.path.dirname(built), src)):
                problems.append(f"{built}: image {src} is missing from the site")
        for href in re.findall(r"<a[^>]*href=\"([^\"#]+)[^\"]*\"", body):
            if not docs_site.is_external(href) and not os.path.exists(
                    os.path.join(os.path.dirname(built), href)):
                problems.append(f"{built}: link {href} is missing from the site")
    return problems


def check(repo, site=None):
    problems = []
    for page in docs_site.pages(repo):
        with open(os.path.join(repo, page), encoding="utf-8") as f:
            text = f.read()
        problems += check_page(repo, page, text)
        if page == "README.md" and len(text.splitlines()) > README_MAX_LINES:
            problems.append(f"README.md: {len(text.splitlines())} lines, more than "
                            f"{README_MAX_LINES}: the reference belongs in docs/")
    problems += outside_references(repo)
    if site:
        problems += check_site(repo, site)
    return problems


def self_test():
    import tempfile
    with tempfile.TemporaryDirectory() as repo:
        os.makedirs(os.path.join(repo, "docs", "images"))
        open(os.path.join(repo, "docs", "images", "a.png"), "wb").close()
        with open(os.path.join(repo, "docs", "metrics.md"), "w") as f:
            f.write("# Metrics\n\n## Recall@N\n\n## Calibration error (ECE)\n")
        good = ("# Guide\n[r](metrics.md#recalln) [e](metrics.md#calibration-error-ece) "
                "![a](images/a.png) [up](../README.md) [web](https://example.org)\n"
                "```\n[not a link](nowhere.md)\n```\n")
        with open(os.path.join(repo, "README.md"), "w") as f:
            f.write("# STUN\n[guide](docs/guide.md)\n")
        with open(os.path.join(repo, "docs", "guide.md"), "w") as f:
            f.write(good)
        assert check(repo) == [], check(repo)
        with open(os.path.join(repo, "docs", "guide.md"), "a") as f:
            f.write("[m](metrics.md#recall) ![b](images/b.png) [x](../../outside.md)\n"
                    "see ../shared/spec/evaluation.md\n")
        got = "\n".join(check(repo))
        for expected in ("no heading '#recall'", "images/b.png", "leaves the repository",
                         "outside the repository: see ../shared"):
            assert expected in got, (expected, got)
        with open(os.path.join(repo, "README.md"), "a") as f:
            f.write("line\n" * 300)
        assert "more than 260" in "\n".join(check(repo))
        assert docs_site.slug("`stun eval` and mAP@N (measured)") == "stun-eval-and-mapn-measured"
        assert docs_site.headings("## A\n## A\n```\n## B\n```\n") == {"a", "a-1"}
        assert docs_site.rewrite("docs/gui/x.md", "../metrics.md#ause") == "../metrics.html#ause"
        assert docs_site.rewrite("README.md", "docs/gui/") == "docs/gui/index.html"
        assert docs_site.rewrite("README.md", "scripts/setup.sh") is None
    print("docs_links self-test passed")


def main():
    if sys.argv[1:] == ["--self-test"]:
        self_test()
        return 0
    if not sys.argv[1:] or sys.argv[1].startswith("-"):
        print(__doc__, file=sys.stderr)
        return 2
    repo = sys.argv[1]
    site = sys.argv[sys.argv.index("--site") + 1] if "--site" in sys.argv else None
    problems = check(repo, site)
    for p in problems:
        print(p)
    n = len(docs_site.pages(repo))
    print(f"{n} pages checked{' and their site' if site else ''}: {len(problems)} problems")
    return 1 if problems or n == 0 else 0


if __name__ == "__main__":
    sys.exit(main())
