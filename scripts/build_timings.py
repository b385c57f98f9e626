#!/usr/bin/env python3
"""Summarise a `cargo build --timings` report: wall time, CPU use, and where the time went.

Usage: python3 scripts/build_timings.py REPORT.html [OLD_REPORT.html] [--top N]
                                         [--profile Cargo.toml]

REPORT is the HTML file cargo writes under target/cargo-timings/ (cargo-timing.html is the
newest). With a second report, each crate's time is shown beside the other's. With --profile,
the crates are also summed by the opt-level that manifest's [profile.release.package] gives
them ("default" for the rest). Standard library only, so it runs before any venv exists.
"""

import collections
import json
import re
import sys
import tomllib

# Crates grouped by the prefix of their name, so a family (zenoh-*, burn-*, wgpu-*) reads as one.
FAMILIES = ["zenoh", "burn", "wgpu", "naga", "stabby", "rapier", "parry", "regex", "tokio",
            "clap", "toml", "tracing", "usvg", "rustybuzz", "tiny-skia", "zstd", "lz4", "gemm",
            "hri-", "serde", "mcap", "binrw", "nalgebra"]


def fail(message):
    print(f"build_timings: error: {message}", file=sys.stderr)
    sys.exit(1)


def read_array(text, name, path):
    match = re.search(r"const " + name + r" = (\[.*?\]);\n", text, re.S)
    if not match:
        fail(f"{path}: no `const {name} = [...]` in it (is it a cargo --timings report?)")
    return json.loads(match.group(1))


def load(path):
    try:
        with open(path, encoding="utf-8") as handle:
            text = handle.read()
    except OSError as error:
        fail(f"{path}: cannot read: {error}")
    units = read_array(text, "UNIT_DATA", path)
    cpu = read_array(text, "CPU_USAGE", path)
    per_crate = collections.Counter()
    for unit in units:
        per_crate[unit["name"]] += unit["duration"]
    wall = max((u["start"] + u["duration"] for u in units), default=0.0)
    mean_cpu = sum(u for _, u in cpu) / len(cpu) if cpu else float("nan")
    return {"units": len(units), "wall": wall, "cpu": mean_cpu,
            "unit_seconds": sum(per_crate.values()), "per_crate": per_crate}


def family(name):
    return next((f for f in FAMILIES if name.startswith(f)), "other")


def release_opt_levels(path):
    """Package name -> opt-level from a manifest's [profile.release.package] ("*" left out)."""
    try:
        with open(path, "rb") as handle:
            manifest = tomllib.load(handle)
    except (OSError, tomllib.TOMLDecodeError) as error:
        fail(f"{path}: cannot read it as TOML: {error}")
    packages = manifest.get("profile", {}).get("release", {}).get("package", {})
    return {name: str(table["opt-level"]) for name, table in packages.items()
            if name != "*" and isinstance(table, dict) and "opt-level" in table}


def main(argv):
    top = 30
    paths = []
    profile = None
    args = iter(argv)
    for arg in args:
        if arg == "--profile":
            profile = next(args, None)
            if profile is None:
                fail("--profile needs a Cargo.toml")
        elif arg == "--top":
            value = next(args, None)
            if value is None or not value.isdigit():
                fail("--top needs a whole number")
            top = int(value)
        else:
            paths.append(arg)
    if not 1 <= len(paths) <= 2:
        fail("expected REPORT.html [OLD_REPORT.html] [--top N] [--profile Cargo.toml]")
    levels = release_opt_levels(profile) if profile else None
    new = load(paths[0])
    old = load(paths[1]) if len(paths) == 2 else None
    reports = [("this", new)] + ([("other", old)] if old else [])
    for label, r in reports:
        print(f"{label}: {r['units']} units, wall {r['wall']:.0f} s, mean CPU {r['cpu']:.1f} % "
              f"of all cores, unit time summed {r['unit_seconds']:.0f} s")
    families = collections.Counter()
    old_families = collections.Counter()
    for name, seconds in new["per_crate"].items():
        families[family(name)] += seconds
    if old:
        for name, seconds in old["per_crate"].items():
            old_families[family(name)] += seconds
    print("\nunit seconds by family" + (" (this / other)" if old else ""))
    for name, seconds in families.most_common():
        other = f" / {old_families[name]:7.1f}" if old else ""
        print(f"  {seconds:7.1f}{other}  {name}")
    if levels is not None:
        groups = collections.Counter()
        old_groups = collections.Counter()
        for name, seconds in new["per_crate"].items():
            groups[levels.get(name, "default")] += seconds
        if old:
            for name, seconds in old["per_crate"].items():
                old_groups[levels.get(name, "default")] += seconds
        print(f"\nunit seconds by opt-level in {profile}" + (" (this / other)" if old else ""))
        for level in sorted(groups):
            count = sum(1 for v in levels.values() if v == level) if level != "default" else None
            other = f" / {old_groups[level]:7.1f}" if old else ""
            label = f"opt-level {level} ({count} packages)" if count is not None else "the rest"
            print(f"  {groups[level]:7.1f}{other}  {label}")
    print(f"\ntop {top} crates" + (" (this / other)" if old else ""))
    for name, seconds in new["per_crate"].most_common(top):
        other = f" / {old['per_crate'][name]:7.1f}" if old else ""
        print(f"  {seconds:7.1f}{other}  {name}")


if __name__ == "__main__":
    main(sys.argv[1:])
