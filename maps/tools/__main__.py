"""Write (or, with --check, verify) every shipped map."""

from __future__ import annotations

import argparse
import sys

from maps import MAPS_DIR

from . import build_demo_hospital, build_tape_courses, build_test_courses
from .mapgen import write_or_check


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m maps.tools", description=__doc__)
    parser.add_argument("--check", action="store_true", help="fail if a committed map differs")
    args = parser.parse_args(argv)
    ok = True
    for name, build in (
        ("demo_hospital.yaml", build_demo_hospital.build),
        ("test_courses.yaml", build_test_courses.build),
        ("tape_courses.yaml", build_tape_courses.build),
    ):
        ok &= write_or_check(MAPS_DIR / name, build(), check=args.check)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
