#!/usr/bin/env python3
"""bridge.roslibjs: sanrl-simbot against roslibjs, a third-party rosbridge v2 client.

Usage: run_roslib_test.py SIMBOT NODE_MODULES_DIR SOURCE_DIR [MODE [SIMBOT_ARG ...]]

Starts `SIMBOT --port 0 --verbose SIMBOT_ARG...`, learns its port from the stderr line
`... on ws://127.0.0.1:PORT`, runs `node SOURCE_DIR/roslib_client.mjs ws://127.0.0.1:PORT MODE`
(MODE map, the default, or office) with NODE_PATH=NODE_MODULES_DIR/node_modules (where
`npm ci` installed roslib), and always
stops the simbot. Fails (exit 1) if the client fails, if the simbot logs a protocol error
about the client's requests, if the simbot dies, or after 60 s. The node executable is
$SANRL_NODE, else `node` on PATH.
"""

import os
import queue
import re
import shutil
import signal
import subprocess
import sys
import threading
import time

TIMEOUT = 60.0  # s, the whole test
READY = re.compile(r" on ws://127\.0\.0\.1:(\d+)\s*$")
# The simbot's --verbose lines about a client that are not complaints about what it sent.
CLIENT_LINE = re.compile(r"\[Client \d+\]")
CLIENT_OK = re.compile(r"\[Client \d+\] (connected|disconnected|Subscribed to \S+)$")


def fail(message):
    print(f"bridge.roslibjs: FAIL: {message}", file=sys.stderr, flush=True)
    return 1


def stop(proc):
    if proc.poll() is not None:
        return
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(timeout=5)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def main(argv):
    if len(argv) < 4:
        print(__doc__, file=sys.stderr)
        return 2
    simbot, modules_dir, source_dir = (os.path.abspath(a) for a in argv[1:4])
    mode = argv[4] if len(argv) > 4 else "map"
    simbot_args = argv[5:]
    client = os.path.join(source_dir, "roslib_client.mjs")
    node_modules = os.path.join(modules_dir, "node_modules")
    node = os.environ.get("SANRL_NODE") or shutil.which("node")
    if not node:
        return fail("node not found (set SANRL_NODE or put node on PATH; docker/install-deps.sh installs it)")
    for path, what in ((simbot, "sanrl-simbot"), (client, "roslib_client.mjs"),
                       (os.path.join(node_modules, "roslib"), "roslib in node_modules (run the build: npm ci)")):
        if not os.path.exists(path):
            return fail(f"{what} not found at {path}")

    deadline = time.monotonic() + TIMEOUT
    bot = subprocess.Popen([simbot, "--port", "0", "--verbose", *simbot_args], stdin=subprocess.DEVNULL,
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, bufsize=1)
    lines = queue.Queue()
    log = []

    def drain():  # every stderr line, so the pipe never fills; None at EOF
        for line in bot.stderr:
            log.append(line.rstrip("\n"))
            lines.put(line.rstrip("\n"))
        lines.put(None)

    threading.Thread(target=drain, daemon=True).start()

    def show_log():
        print("---- sanrl-simbot stderr ----", file=sys.stderr)
        for line in log:
            print(line, file=sys.stderr)
        print("----", file=sys.stderr, flush=True)

    try:
        port = None
        while port is None:
            left = deadline - time.monotonic()
            if left <= 0:
                show_log()
                return fail(f"sanrl-simbot did not print its port in {TIMEOUT:.0f} s")
            try:
                line = lines.get(timeout=min(left, 1.0))
            except queue.Empty:
                continue
            if line is None:
                bot.wait()
                show_log()
                return fail(f"sanrl-simbot exited ({bot.returncode}) before serving")
            m = READY.search(line)
            if m:
                port = int(m.group(1))
        url = f"ws://127.0.0.1:{port}"
        print(f"bridge.roslibjs: sanrl-simbot serves {url}", flush=True)

        env = dict(os.environ, NODE_PATH=node_modules)
        try:
            result = subprocess.run([node, client, url, mode], cwd=modules_dir, env=env, stdin=subprocess.DEVNULL,
                                    timeout=max(deadline - time.monotonic(), 1.0))
        except subprocess.TimeoutExpired:
            show_log()
            return fail(f"the roslib client did not finish within the test's {TIMEOUT:.0f} s")

        alive = bot.poll() is None
        stop(bot)
        time.sleep(0.1)  # let the drain thread take the last lines
        show_log()
        complaints = [l for l in log if CLIENT_LINE.search(l) and not CLIENT_OK.search(l)]
        complaints += [l for l in log if "ignored a message" in l]
        if result.returncode != 0:
            return fail(f"the roslib client failed (exit {result.returncode}); see its output above")
        if not alive:
            return fail(f"sanrl-simbot died during the test (exit {bot.returncode})")
        if complaints:
            return fail("sanrl-simbot rejected some of roslib's requests:\n  " + "\n  ".join(complaints))
        print("bridge.roslibjs: PASS", flush=True)
        return 0
    finally:
        stop(bot)


if __name__ == "__main__":
    sys.exit(main(sys.argv))
