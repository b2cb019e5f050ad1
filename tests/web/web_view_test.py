#!/usr/bin/env python3
"""magcal_log --web end to end, in headless Chromium.

magcal_sim --pty is the device; magcal_log --web 0 serves the live view on a free port;
Debian's chromium, driven through chromedriver by Debian's python3-selenium, loads it:
  - after a few seconds the page shows "N samples" (N > 0), a coverage figure and a fit;
  - the page's status line is the terminal's, word for word in format;
  - a screenshot is not blank: the two views are drawn (pixel variance, colours);
  - the save button writes a calibration that magcal_fit --apply loads;
  - the browser console shows no errors;
  - a foreign Host header, a path outside the assets and a save without the page's
    token are refused.
Exit 0 on success, 1 on a failure, 77 (ctest's skip) when chromium, chromedriver or
selenium are missing, except under CI=true, where a missing browser is a failure.
"""

import argparse
import http.client
import io
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

SKIP = 77
# Deadline for anything the test waits for, seconds: far above what each step takes on
# an idle machine (a second or two), for a loaded CI machine.
TIMEOUT_S = 30.0
# Samples before the save is pressed: with the simulated device's tumble, 3000 samples
# cover over half the sphere, where the default fit options accept a calibration.
SAVE_AFTER_SAMPLES = 3000
# A blank or single-colour view has a pixel standard deviation near 0 and a handful of
# colours; the drawn point cloud and sphere give tens and thousands.
MIN_VIEW_STDDEV = 8.0
MIN_VIEW_COLOURS = 200

# Chromium on a machine without a network or a display (the test's browser is always
# a fresh profile: no first-run, sync, update or field-trial connections to hang on).
CHROMIUM_FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--disable-dev-shm-usage", "--window-size=1280,1000", "--hide-scrollbars",
]


class Failure(Exception):
    pass


def check(condition, message):
    if not condition:
        raise Failure(message)


def skip_or_fail(why):
    if os.environ.get("CI"):
        print(f"FAIL: {why}; CI must run this test (scripts/lib/common.sh installs "
              "chromium, chromium-driver and python3-selenium)")
        sys.exit(1)
    print(f"SKIP: {why}")
    sys.exit(SKIP)


def wait_for(what, predicate, timeout_s=TIMEOUT_S):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.1)
    raise Failure(f"timed out after {timeout_s:.0f} s waiting for {what}")


def raw_request(port, text):
    """Sends `text` as it is (no normalisation of the path) and returns the status."""
    with socket.create_connection(("127.0.0.1", port), timeout=TIMEOUT_S) as s:
        s.sendall(text.encode())
        reply = b""
        while b"\r\n" not in reply:
            chunk = s.recv(4096)
            if not chunk:
                break
            reply += chunk
    match = re.match(rb"HTTP/1\.1 (\d{3})", reply)
    return int(match.group(1)) if match else 0


def check_refusals(port):
    own = f"127.0.0.1:{port}"
    cases = [
        ("a foreign Host", f"GET / HTTP/1.1\r\nHost: evil.example:{port}\r\n"
                           "Connection: close\r\n\r\n", 403),
        ("a foreign Host on the stream", f"GET /events HTTP/1.1\r\nHost: "
                                         f"attacker.example:{port}\r\n"
                                         "Connection: close\r\n\r\n", 403),
        ("a path outside the assets", f"GET /../../../../etc/passwd HTTP/1.1\r\n"
                                      f"Host: {own}\r\nConnection: close\r\n\r\n", 404),
        ("an encoded path outside", f"GET /%2e%2e/%2e%2e/etc/passwd HTTP/1.1\r\n"
                                    f"Host: {own}\r\nConnection: close\r\n\r\n", 404),
        ("a save without the token", f"POST /api/save HTTP/1.1\r\nHost: {own}\r\n"
                                     "Content-Length: 0\r\nConnection: close\r\n\r\n", 403),
    ]
    for what, text, expected in cases:
        status = raw_request(port, text)
        check(status == expected, f"{what}: HTTP {status}, expected {expected}")
    # And the page itself, as a client that is not a browser gets it.
    connection = http.client.HTTPConnection("127.0.0.1", port, timeout=TIMEOUT_S)
    connection.request("GET", "/app.js")
    check(connection.getresponse().status == 200, "GET /app.js was not served")
    connection.close()


def start_device(sim, folder):
    device = subprocess.Popen(
        [sim, "--pty", "--rate", "1000", "--samples", "10000000"],
        stdout=subprocess.PIPE, stderr=open(os.path.join(folder, "sim.err"), "w"),
        text=True)
    pty = device.stdout.readline().strip()
    check(pty.startswith("/dev/"), f"magcal_sim printed no pty: {pty!r}")
    return device, pty


def start_logger(log, pty, folder):
    err_path = os.path.join(folder, "log.err")
    logger = subprocess.Popen(
        [log, "-p", pty, "-o", os.path.join(folder, "out.csv"), "--web", "0",
         "--status", "tty"],
        stdout=subprocess.DEVNULL, stderr=open(err_path, "w"))

    def url():
        with open(err_path) as f:
            match = re.search(r"live view at (http://127\.0\.0\.1:(\d+)/)", f.read())
        if logger.poll() is not None:
            raise Failure(f"magcal_log exited {logger.returncode}: "
                          + open(err_path).read())
        return match
    match = wait_for("magcal_log's live view URL", url)
    return logger, match.group(1), int(match.group(2)), err_path


def start_browser(chromium, chromedriver, folder):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for flag in CHROMIUM_FLAGS:
        options.add_argument(flag)
    options.add_argument("--user-data-dir=" + os.path.join(folder, "chromium-profile"))
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    service = Service(executable_path=chromedriver,
                      log_path=os.path.join(folder, "chromedriver.log"))
    driver = webdriver.Chrome(service=service, options=options)
    driver.set_page_load_timeout(TIMEOUT_S)
    return driver


def text_of(driver, element_id):
    from selenium.webdriver.common.by import By
    return driver.find_element(By.ID, element_id).text


def check_views_drawn(driver, png, screenshot_path):
    from PIL import Image, ImageStat
    from selenium.webdriver.common.by import By
    image = Image.open(io.BytesIO(png)).convert("RGB")
    if screenshot_path:
        image.save(screenshot_path, optimize=True)
    ratio = driver.execute_script("return window.devicePixelRatio") or 1
    for view in ("raw-view", "sphere-view"):
        r = driver.find_element(By.ID, view).rect
        box = tuple(round(v * ratio) for v in
                    (r["x"], r["y"], r["x"] + r["width"], r["y"] + r["height"]))
        part = image.crop(box)
        stddev = max(ImageStat.Stat(part.convert("L")).stddev[0], 0.0)
        colours = len(part.getcolors(maxcolors=1 << 20) or [])
        print(f"  {view}: {part.size[0]}x{part.size[1]} px, stddev {stddev:.1f}, "
              f"{colours} colours")
        check(stddev >= MIN_VIEW_STDDEV and colours >= MIN_VIEW_COLOURS,
              f"{view} looks blank: stddev {stddev:.1f}, {colours} colours")


def check_status_words(driver, err_path):
    samples = text_of(driver, "w-samples")
    match = re.fullmatch(r"(\d+) samples", samples)
    check(match and int(match.group(1)) > 0, f"no sample count: {samples!r}")
    coverage = text_of(driver, "w-coverage")
    check(re.fullmatch(r"coverage \d+ % of 90 %", coverage), f"coverage: {coverage!r}")
    # The page's line is the terminal's: the same function made both.
    line = text_of(driver, "w-line")
    pattern = (r"\d+ samples  \d+\.\d Hz  lost \d+  bad \d+  coverage \d+ % of 90 %"
               r"  rms \d+\.\d\d  heading \d+\.\d\d deg(  \(.+\))?")
    check(re.fullmatch(pattern, line), f"the page's status line: {line!r}")
    # --status tty: each redraw erases the area drawn before (carriage return, cursor
    # up, "\033[J") and draws its lines: the same words, with the elapsed time first,
    # the coverage as a bar too, the hint on a line of its own. Put back in the page's
    # order, they must read as the page's line.
    with open(err_path) as f:
        redraws = f.read().split("\033[J")
    terminal = []
    for redraw in redraws:
        lines = [re.sub(r"\r|\033\[A", "", l) for l in redraw.split("\n")]
        if len(lines) < 2 or not lines[0].startswith("elapsed "):
            continue
        words = (re.sub(r"^elapsed \d+:\d\d  ", "", lines[0]) + "  " +
                 re.sub(r"^coverage \[[#|-]+\]", "coverage", lines[1]))
        if len(lines) > 2 and lines[2].startswith("next: "):
            words += f"  ({lines[2][len('next: '):]})"
        terminal.append(words)
    check(any(re.fullmatch(pattern, l) for l in terminal),
          f"no terminal status line like the page's {line!r}: {terminal[-3:]}")
    print(f"  page: {line}")


def run(args, folder):
    device, pty = start_device(args.sim, folder)
    logger = driver = None
    try:
        logger, url, port, err_path = start_logger(args.log, pty, folder)
        check_refusals(port)
        print(f"  refusals checked on {url}")
        driver = start_browser(args.chromium, args.chromedriver, folder)
        driver.get(url)

        def enough_samples():
            match = re.fullmatch(r"(\d+) samples", text_of(driver, "w-samples"))
            return (match and int(match.group(1)) >= SAVE_AFTER_SAMPLES
                    and text_of(driver, "w-heading"))
        wait_for(f"{SAVE_AFTER_SAMPLES} samples and a fit on the page", enough_samples)
        check_status_words(driver, err_path)
        check_views_drawn(driver, driver.get_screenshot_as_png(), args.screenshot)

        from selenium.webdriver.common.by import By
        driver.find_element(By.ID, "save").click()
        result = wait_for("the save's result",
                          lambda: re.match(r"(wrote|fit |.* exists)",
                                           text_of(driver, "save-result")))
        message = text_of(driver, "save-result")
        check(message.startswith("wrote "), f"the save failed: {message!r}")
        calibration = os.path.join(folder, "cal.json")
        check(os.path.exists(calibration), f"{calibration} not written: {message!r}")
        applied = subprocess.run(
            [args.fit, "--apply", calibration, os.path.join(folder, "out.csv")],
            capture_output=True, text=True, timeout=TIMEOUT_S)
        check(applied.returncode == 0,
              f"magcal_fit --apply exited {applied.returncode}: {applied.stderr}")
        rows = [l for l in applied.stdout.splitlines() if l and l[0] != "#"]
        check(len(rows) > SAVE_AFTER_SAMPLES, f"--apply wrote {len(rows)} lines")
        print(f"  save: {message}; magcal_fit --apply: {len(rows)} lines")

        logger.send_signal(signal.SIGINT)
        code = logger.wait(timeout=TIMEOUT_S)
        check(code == 0, f"magcal_log exited {code}: " + open(err_path).read())
        wait_for("the page to say the session ended",
                 lambda: "session ended" in text_of(driver, "state"))

        errors = [entry for entry in driver.get_log("browser")
                  if entry["level"] in ("SEVERE", "ERROR")]
        check(not errors, "browser console errors: " +
              "; ".join(e["message"] for e in errors))
        print("  browser console: no errors")
    finally:
        if driver is not None:
            driver.quit()
        for process in (logger, device):
            if process is not None and process.poll() is None:
                process.kill()
                process.wait()


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--log", required=True, help="magcal_log")
    parser.add_argument("--sim", required=True, help="magcal_sim")
    parser.add_argument("--fit", required=True, help="magcal_fit")
    parser.add_argument("--chromium", default="/usr/bin/chromium")
    parser.add_argument("--chromedriver", default="/usr/bin/chromedriver")
    parser.add_argument("--screenshot", help="also save the screenshot here (PNG)")
    args = parser.parse_args()

    for program, package in ((args.chromium, "chromium"),
                             (args.chromedriver, "chromium-driver")):
        if not shutil.which(program):
            skip_or_fail(f"{program} not found (Debian: {package})")
    try:
        import PIL  # noqa: F401
        import selenium  # noqa: F401
    except ImportError as error:
        skip_or_fail(f"{error.name} not importable by {sys.executable} "
                     "(Debian: python3-selenium, python3-pil)")

    started = time.monotonic()
    folder = tempfile.mkdtemp(prefix="magcal_web_test.")
    try:
        run(args, folder)
    except Failure as failure:
        print(f"FAIL: {failure} (files kept in {folder})")
        return 1
    shutil.rmtree(folder, ignore_errors=True)
    print(f"PASS in {time.monotonic() - started:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
