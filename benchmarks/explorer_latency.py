"""Explorer responsiveness: slider change -> readouts, meshes, arc and plots pushed to the browser.

    python benchmarks/explorer_latency.py [--n 40] [--browser]

Server side (always): a session on the server-wide GUI; each sample sets one slider's
value from Python (which runs its callback exactly as a browser event does), waits until
the worker has evaluated the design, rebuilt the scene and plots and flushed the messages,
and records the request -> flushed time (``ExplorerSession.latencies``). It also times the
parts: ``compute_view`` (evaluation + meshes + plot arrays) and the push.

``--browser`` adds an end-to-end figure in headless Chromium (SwiftShader software WebGL):
slider value set on the server -> the new lambda text is in the page's DOM. This
includes the browser's render work, which on software rendering is far slower than on a
real GPU; treat it as an upper bound.

Target (issue 5): <= 100 ms from slider change to scene and plots updated.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from explorer.app import ExplorerApp, compute_view  # noqa: E402
from model.design import DESIGN_SPACE  # noqa: E402
from model.evaluate import evaluate_design  # noqa: E402

#: variables swept (one slider each, a small range around the opening design)
SWEEP = ("mdot_ox0", "L_g", "theta_PO_deg", "t_co", "eps_0")


def _stats(xs) -> str:
    a = np.asarray(xs) * 1e3
    return (f"median {np.median(a):6.1f} ms  p90 {np.percentile(a, 90):6.1f} ms  max {a.max():6.1f} ms  "
            f"(n = {a.size})")


def values(session, n: int):
    lo, hi = DESIGN_SPACE.bounds(session.design.propellant)
    for k in range(n):
        name = SWEEP[k % len(SWEEP)]
        i = DESIGN_SPACE.index(name)
        v0 = float(getattr(session.start_design, name))
        v = v0 + (0.01 + 0.002 * (k // len(SWEEP))) * (hi[i] - lo[i]) * (1 if k % 2 else -1)
        yield name, float(np.clip(v, lo[i], hi[i]))


def server_side(n: int) -> dict:
    app = ExplorerApp(port=0, debounce_s=0.005)
    try:
        s = app.create_session()
        assert s.wait_idle(120)  # first evaluation includes JIT warm-up: excluded
        s.latencies.clear()
        comp = []
        for name, v in values(s, n):
            t = time.perf_counter()
            compute_view(s.design.replace(**{name: v}))
            comp.append(time.perf_counter() - t)
        ev_t = []
        for name, v in values(s, n):
            d = s.design.replace(**{name: v})
            t = time.perf_counter()
            evaluate_design(d)
            ev_t.append(time.perf_counter() - t)
        for name, v in values(s, n):
            s.w_sliders[name].value = v
            assert s.wait_idle(30)
        lat = list(s.latencies)
        # a burst: 30 drag events as fast as possible, the latest must win
        s.latencies.clear()
        t0 = time.perf_counter()
        for v in np.linspace(2000.0, 3000.0, 30):
            s.w_sliders["t_co"].value = float(v)
        assert s.wait_idle(30)
        burst = time.perf_counter() - t0
        renders = len(s.latencies)
        assert s.view.design == s.design and not s.errors
        return {"latency": lat, "compute": comp, "evaluate": ev_t, "burst_s": burst, "burst_renders": renders}
    finally:
        app.stop()


def browser_side(n: int) -> list[float]:
    from playwright.sync_api import sync_playwright

    app = ExplorerApp(port=0)
    out = []
    try:
        with sync_playwright() as pw:
            b = pw.chromium.launch(executable_path="/usr/bin/chromium", args=[
                "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
                "--disable-sync", "--no-first-run"])
            page = b.new_page(viewport={"width": 1280, "height": 800})
            page.goto(app.url)
            page.wait_for_function("document.body.innerText.includes('λ =')", timeout=60000)
            while not app.sessions:
                time.sleep(0.05)
            s = next(iter(app.sessions.values()))
            s.wait_idle(60)
            for name, v in values(s, n):
                lam = evaluate_design(s.design.replace(**{name: v})).report(0)["lambda"]
                txt = f"λ = {lam:.4f}"
                if txt in page.inner_text("body"):
                    continue  # readout would not change: nothing to time
                t = time.perf_counter()
                s.w_sliders[name].value = v
                page.wait_for_function("t => document.body.innerText.includes(t)", arg=txt, timeout=30000,
                                       polling="raf")
                out.append(time.perf_counter() - t)
            b.close()
    finally:
        app.stop()
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=40, help="slider changes to time")
    p.add_argument("--browser", action="store_true", help="also time end to end in headless Chromium")
    a = p.parse_args(argv)
    r = server_side(a.n)
    print("server side, slider change -> scene, readouts and plots flushed to the websocket")
    print("  end to end     :", _stats(r["latency"]))
    print("  compute_view   :", _stats(r["compute"]), " (evaluate + meshes + plot arrays)")
    print("  evaluate only  :", _stats(r["evaluate"]))
    print(f"  burst of 30 drag events: settled after {r['burst_s'] * 1e3:.0f} ms with {r['burst_renders']} renders "
          "(latest value wins)")
    if a.browser:
        lat = browser_side(min(a.n, 20))
        print("browser (headless Chromium, software WebGL), server slider change -> new lambda in the DOM")
        print("  end to end     :", _stats(lat) if lat else "no samples")
    ok = statistics.median(r["latency"]) <= 0.1
    print("target <= 100 ms (median, server side):", "met" if ok else "NOT met")
    return 0


if __name__ == "__main__":
    sys.exit(main())
