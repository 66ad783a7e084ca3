#!/usr/bin/env python3
"""Checks that the repository's references to documentation stay inside the repository.

Usage: check_doc_refs.py [--no-sections] [--list] REPO_ROOT

Scans every tracked text file (`git ls-files`; without git, every file under REPO_ROOT outside
.git/ and build*/ directories; files that are not UTF-8 text, e.g. PNG, are skipped) and reports,
as FILE:LINE: message,

  1. every path into a top-level folder of the repository (docs/, core/, service/, tests/,
     bench/, scripts/, deploy/, idl/, fuzz/: in code, docs, scripts and the Dockerfile alike)
     that does not resolve. Only the path part counts: in "docs/method.md §3" it is
     docs/method.md; trailing punctuation is dropped. A path resolves when it exists in
     REPO_ROOT; or under an include root (tests/ for the tests' "service/cli/x.h", core/include/
     goniobias/ for the short "core/pass.h"); or with a source extension added (a build target
     such as bench/fit_benchmark, named after bench/fit_benchmark.cc); a glob (docs/*.md,
     core/*.cc as git and find read it, across folders) must match a tracked file or name an
     existing folder (a lint pattern such as bench/*.h that matches nothing yet). A folder name
     that is part of a longer path (tests/docs/..., build/bench/..., https://host/docs/...) is
     not a reference to the top-level folder;
  2. every section reference "docs/<file>.md §N" or "§N.M" whose file has no heading numbered
     N (or N.M), e.g. "## 3. The roots" or "### 3.2 The solver" (--no-sections: skip this);
  3. every mention of the private notes that were never part of the repository (the upper-case
     method, Fast DDS, style and TDM notes listed in FORBIDDEN below, or a path into the shared
     notes folder beside the checkout). The repository's own documents are docs/method.md,
     docs/fastdds.md and docs/style.md (lower case). This script itself is exempt from this rule
     (it has to name them; it spells them in pieces so that it does not cite them itself).

--list prints every reference found, valid or not.

Exit status: 0 no problem, 1 problems (all listed), 2 usage error (REPO_ROOT not a directory).
Registered as the ctest `docs_refs` (label docs) by tests/docs/CMakeLists.txt.
"""

import argparse
import fnmatch
import os
import re
import subprocess
import sys

# A path into one of the repository's top-level folders (docs/, core/, service/, ...), not preceded
# by a path or word character (so tests/docs/x and build/bench/x are not read as docs/x, bench/x).
TOP_FOLDERS = ("docs", "core", "service", "tests", "bench", "scripts", "deploy", "idl", "fuzz")
DOC_REF = re.compile(r"(?<![\w./\\$-])(?:" + "|".join(TOP_FOLDERS) + r")/[\w./*-]*")
# A section reference right after a Markdown path: "docs/method.md §3", "§ 6.2", "§5-6" (-> 5).
SECTION_REF = re.compile(r"(?<![\w./\\-])(docs/[\w./-]+\.md)`?\s*§\s*(\d+(?:\.\d+)?)")
# A numbered Markdown heading: "## 3. The roots", "### 3.2 The solver".
NUMBERED_HEADING = re.compile(r"^#{1,6}\s+(\d+(?:\.\d+)*)\.?\s")
# The private notes, spelled in pieces (this file would otherwise cite them itself).
_MD = ".md"
_NOTES = "-" + "NOTES"
_SHARED = "shared" + "/"
FORBIDDEN = [
    (re.compile(re.escape("METHOD" + _MD)), f"METHOD{_MD} is not in the repository: cite docs/method.md"),
    (re.compile("FASTDDS" + _NOTES), f"FASTDDS{_NOTES} is not in the repository: cite docs/fastdds.md"),
    (re.compile(re.escape("STYLE" + _MD)), f"STYLE{_MD} is not in the repository: cite docs/style.md"),
    (re.compile("TDM" + _NOTES), f"TDM{_NOTES} is not in the repository: describe it in docs/"),
    (re.compile(r"(?:\.\./|/work/)" + _SHARED), "a path outside the repository (shared notes)"),
]
SKIP_DIRS = {".git", "node_modules"}
TRAILING = ".,;:)]}'\"`"


def tracked_files(root):
    """Repository-relative paths of the files to scan."""
    try:
        out = subprocess.run(["git", "-C", root, "ls-files", "-z"], check=True,
                             capture_output=True).stdout
        files = [f for f in out.decode("utf-8", "replace").split("\0") if f]
        if files:
            return sorted(files)
    except (OSError, subprocess.CalledProcessError):
        pass
    files = []
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = [d for d in dirnames if d not in SKIP_DIRS and not d.startswith("build")]
        for name in filenames:
            files.append(os.path.relpath(os.path.join(dirpath, name), root))
    return sorted(files)


def read_text(path):
    """The file's lines, or None when it is not UTF-8 text."""
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError:
        return None
    if b"\0" in data[:8192]:
        return None
    try:
        return data.decode("utf-8").splitlines()
    except UnicodeDecodeError:
        return None


# Where a path that is not relative to the repository root may be relative to (include roots).
INCLUDE_ROOTS = ("", "tests", os.path.join("core", "include", "goniobias"))
# A build target or a command named after its source.
TARGET_SOURCE_EXTENSIONS = ("", ".cc", ".sh", ".py")


def ref_exists(root, ref, files):
    path = ref.rstrip("/") or "docs"
    if any(c in path for c in "*?["):
        # fnmatch's * crosses "/", as a git pathspec and `find -name` patterns do.
        # A pattern that matches nothing yet is fine where its folder exists (lint's bench/*.h).
        folder = re.split(r"[*?\[]", path, maxsplit=1)[0].rsplit("/", 1)[0]
        return (any(fnmatch.fnmatch(f, path) or fnmatch.fnmatch(f, path + "*") for f in files)
                or os.path.isdir(os.path.join(root, folder)))
    return any(os.path.exists(os.path.join(root, base, path + ext))
               for base in INCLUDE_ROOTS for ext in TARGET_SOURCE_EXTENSIONS)


def headings(root, doc, cache):
    """Section numbers of the numbered headings of a Markdown file (None if unreadable)."""
    if doc not in cache:
        lines = read_text(os.path.join(root, doc))
        cache[doc] = None if lines is None else {
            m.group(1) for m in (NUMBERED_HEADING.match(l) for l in lines) if m}
    return cache[doc]


def main(argv):
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        epilog=__doc__.split("\n", 2)[2],
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("root", metavar="REPO_ROOT", help="root of the repository to check")
    parser.add_argument("--no-sections", action="store_true",
                        help="do not check that cited sections (docs/<file>.md §N) exist")
    parser.add_argument("--list", action="store_true", help="print every reference found")
    args = parser.parse_args(argv)
    root = os.path.abspath(args.root)
    if not os.path.isdir(root):
        print(f"check_doc_refs: {args.root}: not a directory", file=sys.stderr)
        return 2
    self_path = os.path.realpath(__file__)

    problems = []
    n_refs = 0
    n_files = 0
    heading_cache = {}
    files = tracked_files(root)
    for rel in files:
        full = os.path.join(root, rel)
        lines = read_text(full)
        if lines is None:
            continue
        n_files += 1
        is_self = os.path.realpath(full) == self_path
        for lineno, line in enumerate(lines, 1):
            if is_self:  # it names example paths and the forbidden notes in its own rules
                continue
            for m in DOC_REF.finditer(line):
                ref = m.group(0).rstrip(TRAILING)
                n_refs += 1
                ok = ref_exists(root, ref, files)
                if args.list:
                    print(f"{rel}:{lineno}: {ref}{'' if ok else '  (missing)'}")
                if not ok:
                    problems.append(f"{rel}:{lineno}: {ref} does not exist")
            if not args.no_sections:
                for m in SECTION_REF.finditer(line):
                    doc, section = m.group(1), m.group(2)
                    known = headings(root, doc, heading_cache)
                    if known is not None and section not in known:
                        problems.append(f"{rel}:{lineno}: {doc} has no section {section}")
            for pattern, why in FORBIDDEN:
                if pattern.search(line):
                    problems.append(f"{rel}:{lineno}: {why}: {line.strip()[:120]}")

    for p in problems:
        print(p)
    if problems:
        print(f"check_doc_refs: {len(problems)} problem(s) in {n_files} files "
              f"({n_refs} path references)", file=sys.stderr)
        return 1
    print(f"check_doc_refs: ok: {n_refs} path references in {n_files} files")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
