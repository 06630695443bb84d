"""A headless Chromium driven over the DevTools protocol on a pipe (--remote-debugging-pipe).

Standard library only: the protocol's messages are JSON, NUL-terminated, on fds 3 (commands in)
and 4 (replies and events out), so no WebSocket client is needed. Used by the browser tests of
the live view; every wait has a deadline and says what it waited for.
"""
import base64
import json
import os
import select
import shutil
import subprocess
import tempfile
import time


class Failure(Exception):
    pass


def find_chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    raise Failure("no chromium on PATH (Debian: apt-get install chromium)")


class Browser:
    def __init__(self, width=1400, height=1900):
        self.profile = tempfile.mkdtemp(prefix="hilbench-chromium-")
        cmd_r, cmd_w = os.pipe()
        out_r, out_w = os.pipe()

        def child():
            os.dup2(cmd_r, 3)
            os.dup2(out_w, 4)

        self.proc = subprocess.Popen(
            [find_chromium(), "--headless=new", "--no-sandbox", "--disable-gpu", "--no-first-run",
             "--disable-dev-shm-usage", "--remote-debugging-pipe", "--user-data-dir=" + self.profile,
             f"--window-size={width},{height}", "about:blank"],
            pass_fds=(3, 4), preexec_fn=child, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.close(cmd_r)
        os.close(out_w)
        self.wfd, self.rfd = cmd_w, out_r
        self.buf = b""
        self.next_id = 0
        self.events = []
        targets = self.call("Target.getTargets")["targetInfos"]
        page = next(t for t in targets if t["type"] == "page")
        self.session = self.call("Target.attachToTarget", targetId=page["targetId"], flatten=True)["sessionId"]
        for domain in ("Page", "Runtime", "Log"):
            self.call(domain + ".enable", session=True)

    def _read(self, deadline):
        while b"\0" not in self.buf:
            left = deadline - time.monotonic()
            if left <= 0:
                raise Failure("chromium did not answer in time")
            ready, _, _ = select.select([self.rfd], [], [], left)
            if ready:
                chunk = os.read(self.rfd, 1 << 20)
                if not chunk:
                    raise Failure("chromium closed its DevTools pipe")
                self.buf += chunk
        msg, self.buf = self.buf.split(b"\0", 1)
        return json.loads(msg)

    def call(self, method, session=False, timeout=30, **params):
        self.next_id += 1
        msg = {"id": self.next_id, "method": method, "params": params}
        if session:
            msg["sessionId"] = self.session
        os.write(self.wfd, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while True:
            reply = self._read(deadline)
            if reply.get("id") == self.next_id:
                if "error" in reply:
                    raise Failure(f"{method}: {reply['error']}")
                return reply.get("result", {})
            self.events.append(reply)

    def eval(self, expression):
        r = self.call("Runtime.evaluate", session=True, expression=expression, returnByValue=True)
        if "exceptionDetails" in r:
            raise Failure(f"{expression}: {r['exceptionDetails']}")
        return r["result"].get("value")

    def navigate(self, url, timeout=60):
        """Opens url and returns once the page's load event has fired (an event, not a delay)."""
        self.events = [e for e in self.events if e.get("method") != "Page.loadEventFired"]
        self.call("Page.navigate", session=True, url=url)
        deadline = time.monotonic() + timeout
        while not any(e.get("method") == "Page.loadEventFired" for e in self.events):
            self.events.append(self._read(deadline))

    def wait_for(self, expression, what, timeout):
        """Resolves when `expression` is truthy, re-checked in the page on every DOM change (a
        MutationObserver: the page's own updates are the events); fails saying `what` was awaited."""
        js = f"""new Promise((resolve) => {{
            const test = () => {{ try {{ return ({expression}); }} catch (e) {{ return null; }} }};
            const done = (v) => {{ observer.disconnect(); clearTimeout(deadline); resolve(v); }};
            const observer = new MutationObserver(() => {{ const v = test(); if (v) done({{ok: true, value: v}}); }});
            const deadline = setTimeout(() => done({{ok: false, value: test()}}), {int(timeout * 1000)});
            observer.observe(document, {{subtree: true, childList: true, attributes: true, characterData: true}});
            const v = test();
            if (v) done({{ok: true, value: v}});
        }})"""
        r = self.call("Runtime.evaluate", session=True, expression=js, awaitPromise=True, returnByValue=True,
                      timeout=timeout + 30)
        if "exceptionDetails" in r:
            raise Failure(f"waiting for {what}: {r['exceptionDetails']}")
        result = r["result"].get("value") or {}
        if not result.get("ok"):
            raise Failure(f"waited {timeout} s for {what}; last value {result.get('value')!r}")
        return result["value"]

    def screenshot(self, path):
        data = self.call("Page.captureScreenshot", session=True, format="png")["data"]
        raw = base64.b64decode(data)
        with open(path, "wb") as f:
            f.write(raw)
        return raw

    def errors(self):
        """Console errors and uncaught exceptions seen so far."""
        out = []
        for e in self.events:
            m, p = e.get("method"), e.get("params", {})
            if m == "Runtime.exceptionThrown":
                out.append("exception: " + json.dumps(p.get("exceptionDetails", {}))[:400])
            elif m == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
                out.append("console.error: " + json.dumps(p.get("args", []))[:400])
            elif m == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
                out.append("log: " + p["entry"].get("text", "")[:400])
        return out

    def close(self):
        try:
            self.call("Browser.close", timeout=5)
        except Failure:
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        os.close(self.wfd)
        os.close(self.rfd)
        shutil.rmtree(self.profile, ignore_errors=True)
