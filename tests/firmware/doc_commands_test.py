#!/usr/bin/env python3
"""The firmware's build commands as the README and docs/firmware.md write them, run literally.

Each document's shell blocks are read, their `cmake` commands that configure or build
the firmware (`-S firmware`, `--build build/firmware`) are taken as written (backslash
continuations joined) and run with bash from a copy of the repository's root: a scratch
directory whose entries are links to the repository's (its build/ left out, so the
commands' build/firmware is the scratch's own). The image must then exist. The lines that
need a board (copying to the MBED drive, magcal_log on /dev/ttyACM0) are listed, not run.

A document must hold both commands: if a rewrite drops them, this fails rather than
testing nothing. Exit 77 (skip) without arm-none-eabi-gcc, except under CI=true.

    doc_commands_test.py --repo ROOT --work DIR
"""
import argparse
import os
import re
import shutil
import subprocess
import sys

DOCUMENTS = ("README.md", "docs/firmware.md")
FENCE = re.compile(r"^```(\w*)\s*$")


def shell_commands(markdown):
    """The commands of the markdown's sh/bash/shell blocks, continuations joined."""
    commands, block, pending = [], None, ""
    for line in markdown.splitlines():
        fence = FENCE.match(line.strip())
        if fence:
            if block is None:
                block = fence.group(1)
            else:
                block = None
            pending = ""
            continue
        if block not in ("sh", "bash", "shell", "console"):
            continue
        text = line.rstrip()
        if text.endswith("\\"):
            pending += text[:-1].rstrip() + " "
            continue
        text = pending + text.strip()
        pending = ""
        if text.startswith("$ "):
            text = text[2:]
        if text and not text.startswith("#"):
            commands.append(text)
    return commands


def is_configure(command):
    return re.match(r"cmake\s", command) and re.search(r"-S\s+firmware(\s|$)", command)


def is_build(command):
    return re.match(r"cmake\s+--build\s+build/firmware(\s|$)", command)


def scratch_root(repo, work):
    """A directory laid out as the repository's root, without its build/."""
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    for entry in os.listdir(repo):
        if entry in ("build", ".git"):
            continue
        os.symlink(os.path.join(repo, entry), os.path.join(work, entry))
    return work


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repo", required=True)
    parser.add_argument("--work", required=True)
    args = parser.parse_args()
    repo = os.path.abspath(args.repo)

    if shutil.which("arm-none-eabi-gcc") is None:
        message = "arm-none-eabi-gcc not found (scripts/lib/common.sh installs it)"
        if os.environ.get("CI"):
            print("FAIL: " + message)
            return 1
        print("SKIP: " + message)
        return 77

    failures = 0
    ran = {}
    for document in DOCUMENTS:
        with open(os.path.join(repo, document), encoding="utf-8") as f:
            commands = shell_commands(f.read())
        firmware = [c for c in commands if is_configure(c) or is_build(c)]
        if not any(is_configure(c) for c in firmware) or not any(is_build(c) for c in firmware):
            print(f"FAIL: {document}: no `cmake -S firmware ...` and `cmake --build "
                  f"build/firmware` commands in its shell blocks")
            failures += 1
            continue
        for c in commands:
            if "/dev/tty" in c or "/media/" in c:
                print(f"{document}: not run (needs a board): {c}")
        key = tuple(re.sub(r"\s+#.*$", "", c) for c in firmware)  # comments aside
        if key in ran:
            print(f"{document}: the same commands as {ran[key]}, which passed")
            continue
        work = scratch_root(repo, os.path.join(os.path.abspath(args.work),
                                               document.replace("/", "_")))
        env = dict(os.environ)
        # Not part of the commands: lets them hit the cache the other builds filled.
        if shutil.which("ccache") and "CMAKE_C_COMPILER_LAUNCHER" not in env:
            env["CMAKE_C_COMPILER_LAUNCHER"] = "ccache"
            env.setdefault("CCACHE_BASEDIR", work)
            env.setdefault("CCACHE_NOHASHDIR", "1")
        ok = True
        for c in firmware:
            print(f"{document}: $ {c}", flush=True)
            run = subprocess.run(["bash", "-euo", "pipefail", "-c", c], cwd=work, env=env,
                                 stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            if run.returncode != 0:
                print(run.stdout)
                print(f"FAIL: {document}: exit {run.returncode} from: {c}")
                ok = False
                break
        if ok:
            for image in ("magcal_firmware.elf", "magcal_firmware.bin"):
                path = os.path.join(work, "build", "firmware", image)
                if not os.path.isfile(path) or os.path.getsize(path) == 0:
                    print(f"FAIL: {document}: the commands passed but made no {image}")
                    ok = False
        if ok:
            ran[key] = document
            print(f"{document}: ok, build/firmware/magcal_firmware.bin "
                  f"{os.path.getsize(os.path.join(work, 'build/firmware/magcal_firmware.bin'))} B")
        else:
            failures += 1
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
