#!/usr/bin/env python3
"""magcal_log's live status on a real terminal of 80 x 24: tmux is the terminal.

magcal_sim --pty streams a turn about the vertical only (yaw-only) at 100 Hz, which
never reaches the coverage goal, so the area keeps its third line, the hint; magcal_log runs in a detached tmux session
of 80 columns and 24 rows with --status auto (a terminal, so the live area). After 10 s
the screen (tmux capture-pane) must hold at most 3 status lines and no line of an
earlier status scrolled up: one area redrawn in place. Its lines show the elapsed time,
the samples and the rate, the coverage as a bar with its target, and a hint from the
short list. Ctrl-C (tmux send-keys) then ends the session with exit 0 and the CSV.

Exit 77 (skip) without tmux, except under CI=true (scripts/lib/common.sh installs it).

    magcal_log_tty_test.py --log MAGCAL_LOG --sim MAGCAL_SIM --work DIR
                           [--columns 80 --rows 24]

(ctest runs it at 80 x 24 and at 200 x 50, the two sizes the issue saw scroll.)
"""
import argparse
import os
import re
import shutil
import subprocess
import sys
import time

STATUS = re.compile(r"^(elapsed \d+:\d\d  |coverage \[|next: |device )")
HINT = re.compile(r"^next: (turn it slowly through every orientation|turn it upside down|"
                  r"roll it about its [XYZ] axis|"
                  r"point [+-][XYZ] along the field \(down, north of the equator\))$")
COLUMNS, ROWS = 80, 24


def fail(message):
    print("FAIL: " + message)
    return 1


def main():
    global COLUMNS, ROWS
    parser = argparse.ArgumentParser()
    parser.add_argument("--log", required=True)
    parser.add_argument("--sim", required=True)
    parser.add_argument("--work", required=True)
    parser.add_argument("--columns", type=int, default=COLUMNS)
    parser.add_argument("--rows", type=int, default=ROWS)
    args = parser.parse_args()
    COLUMNS, ROWS = args.columns, args.rows
    if shutil.which("tmux") is None:
        if os.environ.get("CI"):
            return fail("tmux not found (scripts/lib/common.sh installs it)")
        print("SKIP: tmux not found")
        return 77
    work = os.path.abspath(args.work)
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    socket = f"magcal_tty_test_{os.getpid()}"
    tmux = ["tmux", "-L", socket, "-f", "/dev/null"]
    env = {k: v for k, v in os.environ.items() if k != "TMUX"}

    sim = subprocess.Popen([args.sim, "--pty", "--rate", "100", "--trajectory", "yaw-only"],
                           stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        pty = sim.stdout.readline().strip()
        if not pty.startswith("/dev/"):
            return fail(f"magcal_sim printed no pty path: {pty!r}")
        csv = os.path.join(work, "out.csv")
        rc_file = os.path.join(work, "rc")
        command = (f"'{args.log}' -p {pty} -o '{csv}' --units uT; "
                   f"echo $? > '{rc_file}'; sleep 60")
        subprocess.run(tmux + ["new-session", "-d", "-s", "log", "-x", str(COLUMNS),
                               "-y", str(ROWS), command], env=env, check=True)
        time.sleep(10.0)
        screen = subprocess.run(tmux + ["capture-pane", "-p", "-t", "log"], env=env,
                                check=True, stdout=subprocess.PIPE, text=True).stdout
        print("the screen after 10 s:\n" + screen)
        with open(os.path.join(work, "screen.txt"), "w") as f:
            f.write(screen)
        lines = screen.splitlines()
        failures = 0
        status = [line for line in lines if STATUS.match(line)]
        if len(status) != 3:
            failures += fail(f"{len(status)} status lines on the screen, expected 3 (the "
                             "figures, the coverage, the hint)")
        earlier = [line for line in lines if " samples " in line]
        if len(earlier) > 1:
            failures += fail(f"{len(earlier)} lines with ' samples ': the status scrolled")
        for line in status:  # (a message may wrap: a long path, say)
            if len(line) > COLUMNS - 1:
                failures += fail(f"a line of {len(line)} columns: {line!r}")
        text = "\n".join(status)
        for word, pattern in (("the elapsed time", r"elapsed 0:(09|1\d)  "),
                              ("the samples and rate", r"\d+ samples  \d+\.\d Hz  "),
                              ("the coverage bar and target",
                               r"coverage \[[#|-]{20}\] \d+ % of 90 %")):
            if not re.search(pattern, text):
                failures += fail(f"no {word} ({pattern}) in the status")
        hints = [line for line in status if line.startswith("next: ")]
        if len(hints) != 1 or not HINT.match(hints[0]):
            failures += fail(f"no hint from the list: {hints!r}")

        subprocess.run(tmux + ["send-keys", "-t", "log", "C-c"], env=env, check=True)
        deadline = time.monotonic() + 30.0
        while not os.path.exists(rc_file) or not open(rc_file).read().strip():
            if time.monotonic() > deadline:
                return fail("magcal_log did not end within 30 s of Ctrl-C")
            time.sleep(0.1)
        rc = open(rc_file).read().strip()
        if rc != "0":
            failures += fail(f"magcal_log exited {rc} after Ctrl-C, expected 0")
        rows = [r for r in open(csv) if r[:1].isdigit()]
        if len(rows) < 500:
            failures += fail(f"{len(rows)} rows in the CSV after 10 s at 100 Hz")
        if failures == 0:
            print(f"ok: {len(status)} status lines at {COLUMNS}x{ROWS}, {len(rows)} rows")
        return 1 if failures else 0
    finally:
        subprocess.run(tmux + ["kill-server"], env=env, stderr=subprocess.DEVNULL)
        sim.terminate()
        sim.wait(timeout=10)


if __name__ == "__main__":
    sys.exit(main())
