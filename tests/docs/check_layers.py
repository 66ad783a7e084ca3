#!/usr/bin/env python3
"""The folders of the tree are layers: a folder may include only itself and the folders before it.

The order (lowest first; docs/style.md "Layout", service/CMakeLists.txt):
  core < common < pipeline < io < store < pool < shard < config < cli < dds < app < main.cc
core/ includes nothing of service/; core's private headers (core/src/internal/) are core's and its
tests' alone. Every quoted #include of a source under core/ or service/ is checked; a backward one
fails with the file, the line and the two layers. Usage: check_layers.py REPO_ROOT
"""
import pathlib
import re
import sys

ORDER = ["core", "common", "pipeline", "io", "store", "pool", "shard", "config", "cli", "dds",
         "app", "main"]
RANK = {name: i for i, name in enumerate(ORDER)}
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"')


def layer_of_source(root: pathlib.Path, path: pathlib.Path) -> str:
    rel = path.relative_to(root).parts
    if rel[0] == "core":
        return "core"
    if rel[0] == "service":
        return "main" if rel[1] == "main.cc" else rel[1]
    raise ValueError(path)


def layer_of_include(target: str) -> str | None:
    first = target.split("/", 1)[0]
    if first == "goniobias":
        return "core"  # goniobias/core/...: the public core headers
    if first in RANK:
        return first
    return None  # generated (goniobias.h, ...PubSubTypes.h) or a relative include


def main() -> int:
    if len(sys.argv) != 2 or sys.argv[1] in ("-h", "--help"):
        print(__doc__.strip())
        return 0 if len(sys.argv) == 2 else 2
    root = pathlib.Path(sys.argv[1]).resolve()
    sources = [p for d in ("core", "service") for p in (root / d).rglob("*")
               if p.suffix in (".h", ".cc")]
    problems = []
    for path in sorted(sources):
        layer = layer_of_source(root, path)
        if layer not in RANK:
            problems.append(f"{path.relative_to(root)}: folder '{layer}' is not in the stated order")
            continue
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            m = INCLUDE.match(line)
            if not m:
                continue
            target = layer_of_include(m.group(1))
            if target is None:
                continue
            if RANK[target] > RANK[layer]:
                problems.append(f"{path.relative_to(root)}:{n}: {layer}/ includes {m.group(1)} "
                                f"({target}/ comes after {layer}/)")
    for p in problems:
        print("check_layers:", p)
    if problems:
        print(f"check_layers: {len(problems)} includes run against the layer order "
              f"({' < '.join(ORDER)})")
        return 1
    print(f"check_layers: ok: {len(sources)} files follow {' < '.join(ORDER)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
