"""The flagship through the API, step by step: FD-3 with the isolators at 70 %, impact test
(7 references × 27 channels, 4 hits of 16 s at 640 Hz, noise 1e-4) → UFF58 bytes → upload
(POST …/measurements) → modal estimate (POST …/modal-estimate) → identification (POST
…/identify). Each step's median over repeats; the API's estimate is set against the
core's estimate_modes on the same FRFs (the baseline, this run), so the service's share
shows. Also the start-up of a fresh database with and without the demo history.
Run: `.venv/bin/python bench/bench_flagship.py [repeats]`.
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fastapi.testclient import TestClient

from app.config import Settings
from app.dynamics import apply_condition, load_preset
from app.dynamics.ema import estimate_modes
from app.dynamics.measurement import FD3_REFERENCES
from app.dynamics.simulate import ImpactSettings, impact_test_frfs
from app.dynamics.uff_io import frf_datasets, uff_bytes
from app.main import create_app
from app.services import auth
from bench.timing import median_time

WORN = {f"isolator-{i}": {"stiffness": 0.7} for i in range(1, 5)}
SETTINGS = ImpactSettings(fs=640, oversample=8, duration_s=16, averages=4, noise=1e-4, seed=7)
F_MAX = 160.0


def _app(folder: str, demo: bool) -> TestClient:
    settings = Settings(
        database_url=f"sqlite:///{folder}/bench.db",
        seed_demo_history=demo,
        analysis_workers=0,  # steps timed in this process, as one request each
        signin_link_at_start=False,
    )
    return TestClient(create_app(settings))


def startup(demo: bool, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            with _app(tmp, demo):
                times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main(repeats: int = 3) -> None:
    fd3 = load_preset("fd3")
    worn = apply_condition(fd3, WORN)
    frfs = impact_test_frfs(worn, FD3_REFERENCES, SETTINGS, F_MAX)
    data = uff_bytes(frf_datasets(frfs, binary=True))
    t_gen = median_time(lambda: impact_test_frfs(worn, FD3_REFERENCES, SETTINGS, F_MAX), repeats, 0)
    t_uff = median_time(lambda: uff_bytes(frf_datasets(frfs, binary=True)), repeats, 0)
    t_core = median_time(lambda: estimate_modes(frfs, fd3, fd3.measurement_points), repeats)
    with tempfile.TemporaryDirectory() as tmp, _app(tmp, False) as client:
        session = client.app.state.session_factory()  # type: ignore[attr-defined]
        key = auth.create_key(session, "bench", "engineer", "bench")[1]
        session.close()
        client.headers["Authorization"] = f"Bearer {key}"
        up, est, ident = [], [], []
        for k in range(repeats):
            r = client.post("/api/machines/1/snapshots", json={"label": f"b{k}", "condition": {}})
            sid = r.json()["id"]
            t0 = time.perf_counter()
            r = client.post(
                f"/api/snapshots/{sid}/measurements",
                files=[("files", ("impact.uff", data, "application/octet-stream"))],
            )
            up.append(time.perf_counter() - t0)
            assert r.status_code == 201, r.text
            t0 = time.perf_counter()
            r = client.post(f"/api/snapshots/{sid}/modal-estimate", json={"shapes": False})
            est.append(time.perf_counter() - t0)
            assert r.status_code == 200, r.text
            n_modes = len(r.json()["modes"])
            t0 = time.perf_counter()
            r = client.post("/api/machines/1/identify", json={"snapshot": sid, "damping": False})
            ident.append(time.perf_counter() - t0)
            assert r.status_code == 200, r.text
            groups = {g["group"]: g["stiffness_factor"] for g in r.json()["groups"]}
    t_start = startup(False, repeats)
    t_demo = startup(True, repeats)
    med = statistics.median
    print(f"flagship through the API, median of {repeats} (UFF {len(data) / 1e6:.1f} MB):")
    print(f"  generate impact test + H1    {t_gen:7.2f} s")
    print(f"  write UFF58 (bytes)          {t_uff:7.2f} s")
    print(f"  upload (parse, store)        {med(up):7.2f} s")
    print(
        f"  modal estimate (API)         {med(est):7.2f} s   {n_modes} modes; core alone "
        f"{t_core:.2f} s (ratio {med(est) / t_core:.2f})"
    )
    print(f"  identification (API)         {med(ident):7.2f} s")
    print("  factors: " + ", ".join(f"{g} {100 * v:.1f} %" for g, v in groups.items()))
    print(
        f"start-up of a fresh database: {t_start:.2f} s; with the demo history {t_demo:.2f} s "
        f"(+{t_demo - t_start:.2f} s)"
    )


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
