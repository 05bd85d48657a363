#!/usr/bin/env python3
"""The folder rule of docs/architecture.md, checked on feel-sim's sources.

- No circle of imports between the folders of sim/src (site, vehicle, scenario, run, io, study);
- none between the files inside sim/src/site and sim/src/vehicle;
- the crate's root files (error.rs, angle.rs) import no folder;
- inside the crate, items are named by the module that defines them, not by lib.rs's
  re-exports (so that every import shows which folder it reaches into).

An import is any `crate::…` or `super::…` path outside a comment. Prints every circle it finds
and exits 1; prints the folder graph and exits 0 otherwise.
"""

import re
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parent.parent / "sim" / "src"  # --self-test points it elsewhere
FLAT_FOLDERS = {"site", "vehicle"}  # no circle between their files either

PATH = re.compile(r"\b(crate|super)::((?:\{[^}]*\}|[A-Za-z_][A-Za-z_0-9]*)(?:::(?:\{[^}]*\}|[A-Za-z_][A-Za-z_0-9]*))*)")


def module_of(path: Path) -> list[str]:
    """The module path of a source file, e.g. site/world.rs -> ['site', 'world']."""
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] in ("mod", "lib"):
        parts = parts[:-1]
    return parts


def code_lines(text: str):
    for number, line in enumerate(text.splitlines(), 1):
        stripped = line.lstrip()
        if stripped.startswith("//"):
            continue
        yield number, line.split("//", 1)[0] if "\"" not in line else line


def first_segments(tail: str) -> list[list[str]]:
    """The leading two segments of each path a `use` tail names (braces expanded one level)."""
    head, _, rest = tail.partition("::")
    if head.startswith("{"):
        names = [n.strip() for n in head[1:-1].split(",") if n.strip()]
        return [[n.split("::")[0].strip()] for n in names]
    second = rest.partition("::")[0]
    if second.startswith("{"):
        return [[head, n.strip().split("::")[0]] for n in second[1:-1].split(",") if n.strip()]
    return [[head, second] if second else [head]]


def main() -> int:
    files = sorted(p for p in SRC.rglob("*.rs"))
    folders = sorted(p.name for p in SRC.iterdir() if p.is_dir())
    problems: list[str] = []
    folder_edges: dict[str, set[str]] = {f: set() for f in folders}
    file_edges: dict[str, set[str]] = {}
    why: dict[tuple[str, str], str] = {}

    for path in files:
        module = module_of(path)
        rel = path.relative_to(SRC)
        text = path.read_text()
        for number, line in code_lines(text):
            for anchor, tail in PATH.findall(line):
                for segs in first_segments(tail):
                    if anchor == "crate":
                        target = segs
                    else:  # super:: from a file (or a mod.rs, whose module is its folder)
                        base = module[:-1] if path.name != "mod.rs" else module[:-1]
                        target = base + segs
                    if not target or not target[0]:
                        continue
                    top = target[0]
                    where = f"{rel}:{number}"
                    if top[0].isupper() and len(module) >= 1 and anchor == "crate":
                        problems.append(
                            f"{where}: `crate::{top}` names a root re-export; use the module "
                            "that defines it"
                        )
                        continue
                    src_top = module[0] if module else None
                    if src_top is None:
                        continue  # lib.rs: the re-exports themselves
                    src_is_folder = (SRC / src_top).is_dir()
                    if not src_is_folder:
                        if (SRC / top).is_dir():
                            problems.append(f"{where}: root file {rel} imports the folder {top}")
                        continue
                    if (SRC / top).is_dir() and top != src_top:
                        folder_edges[src_top].add(top)
                        why.setdefault((src_top, top), where)
                    if src_top in FLAT_FOLDERS and top == src_top and len(target) >= 2 and len(module) >= 2:
                        a, b = module[1], target[1]
                        if (SRC / top / f"{b}.rs").exists() and a != b:
                            file_edges.setdefault(f"{top}/{a}", set()).add(f"{top}/{b}")
                            why.setdefault((f"{top}/{a}", f"{top}/{b}"), where)

    def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
        found, seen = [], set()

        def walk(node, stack):
            for nxt in sorted(edges.get(node, ())):
                if nxt in stack:
                    cycle = stack[stack.index(nxt):] + [nxt]
                    key = frozenset(cycle)
                    if key not in seen:
                        seen.add(key)
                        found.append(cycle)
                elif len(stack) < 32:
                    walk(nxt, stack + [nxt])

        for start in sorted(edges):
            walk(start, [start])
        return found

    for kind, edges in (("folders", folder_edges), ("files", file_edges)):
        for cycle in cycles(edges):
            steps = ", ".join(f"{a} → {b} ({why[(a, b)]})" for a, b in zip(cycle, cycle[1:]))
            problems.append(f"circle between {kind}: {steps}")

    if problems:
        print("module graph: " + str(len(problems)) + " problem(s)")
        for p in problems:
            print("  " + p)
        return 1
    order = ", ".join(f"{f} → {{{', '.join(sorted(t))}}}" for f, t in folder_edges.items() if t)
    print(f"module graph: ok, no circle ({order})")
    return 0


def self_test() -> int:
    """The check itself fails on a made-up tree with a circle between folders and one between
    the files of site/, and passes once both are gone."""
    import tempfile

    global SRC
    with tempfile.TemporaryDirectory() as tmp:
        SRC = Path(tmp)
        files = {
            "site/mod.rs": "pub mod a;\npub mod b;\n",
            "site/a.rs": "use super::b::B;\n",
            "site/b.rs": "use crate::site::a::A;\n",
            "run/mod.rs": "use crate::study::x;\n",
            "study/mod.rs": "// crate::run in a comment is no import\nuse crate::run::Y;\n",
        }
        for name, text in files.items():
            (SRC / name).parent.mkdir(parents=True, exist_ok=True)
            (SRC / name).write_text(text)
        failed = main() == 1
        (SRC / "site/b.rs").write_text("pub struct A;\n")
        (SRC / "study/mod.rs").write_text("// crate::run\n")
        passed = main() == 0
    ok = failed and passed
    print(f"module graph self-test: {'ok' if ok else 'FAILED'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(self_test() if sys.argv[1:] == ["--self-test"] else main())
