#!/usr/bin/env python3
"""Checks an SVG report with an independent XML parser (xml.etree).

usage: check_svg.py [--generate PROGRAM] FILE.svg [MAX_BYTES]
With --generate, runs PROGRAM FILE.svg first. Fails (exit 1) when the file does not parse,
is not SVG, lacks a report panel, or is larger than MAX_BYTES (default 1 MB).
"""
import os
import subprocess
import sys
import xml.etree.ElementTree as ET

SVG = "{http://www.w3.org/2000/svg}"


def main(argv):
    args = argv[1:]
    if len(args) >= 2 and args[0] == "--generate":
        subprocess.run([args[1], args[2]], check=True)
        args = args[2:]
    path = args[0]
    max_bytes = int(args[1]) if len(args) > 1 else 1_000_000
    size = os.path.getsize(path)
    root = ET.parse(path).getroot()  # raises ParseError on malformed XML
    errors = []
    if root.tag != SVG + "svg":
        errors.append(f"root element is {root.tag}, expected {SVG}svg")
    groups = {g.get("id") for g in root.iter(SVG + "g") if g.get("id")}
    for panel in ("raw", "calibrated", "coverage", "residuals"):
        if panel not in groups:
            errors.append(f"no <g id=\"{panel}\"> panel")
    if size > max_bytes:
        errors.append(f"{size} bytes, more than {max_bytes}")
    for error in errors:
        print(f"{path}: {error}", file=sys.stderr)
    if not errors:
        print(f"{path}: well-formed SVG, {size} bytes, panels {sorted(groups)}")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
