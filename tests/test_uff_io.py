"""Universal files and CSV: write → read round trips, H1 against a closed-form SDOF FRF,
and bad files named by dataset or line."""

import numpy as np
import pytest
import pyuff

from app.dynamics import Machine
from app.dynamics.measurement import Channel, MeasurementPoint
from app.dynamics.simulate import ImpactSettings, impact_test
from app.dynamics.uff_io import (
    DataError,
    FrfSet,
    TimeRecord,
    frf_csv,
    frf_datasets,
    h1,
    read_frf_csv,
    read_time_csv,
    read_uff,
    time_csv,
    time_datasets,
    write_uff,
)

M, K, C = 10.0, 4 * 40000.0, 4 * 25.0  # kg, N/m, N·s/m: the SDOF along x


def sdof() -> Machine:
    """One body on four equal springs placed symmetrically about its centre: a force at the
    centre along x moves only x, so the FRF is the SDOF one, 1/(K − ω²M + iωC)."""
    corners = [(1, 1), (1, -1), (-1, 1), (-1, -1)]
    return Machine.from_dict(
        {
            "name": "sdof",
            "bodies": [
                {
                    "name": "mass",
                    "mass": M,
                    "inertia": [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
                    "position": [0, 0, 0],
                }
            ],
            "elements": [
                {
                    "name": f"spring-{i}",
                    "body_a": "mass",
                    "point_a": [0.1 * sx, 0.1 * sy, 0],
                    "body_b": None,
                    "point_b": [0.1 * sx, 0.1 * sy, -0.1],
                    "stiffness": [K / 4] * 3,
                    "damping": [C / 4] * 3,
                }
                for i, (sx, sy) in enumerate(corners)
            ],
        }
    )


@pytest.fixture(scope="module")
def sdof_frf() -> FrfSet:
    pts = [MeasurementPoint(1, "mass", (0.0, 0.0, 0.0))]
    rec = impact_test(
        sdof(),
        pts,
        [Channel(1, 1)],
        [Channel(1, 1), Channel(1, 2), Channel(1, -1)],
        ImpactSettings(fs=1280, duration_s=8, averages=2),
    )
    return h1(rec)


def test_h1_matches_closed_form_sdof(sdof_frf):
    """Noise-free H1 accelerance = −ω²/(K − ω²M + iωC). Tolerance 1e-4 of the peak over
    1–400 Hz: what is left is the pulse's spectrum folded back from above the 20 kHz
    internal rate (measured 6e-6); the anti-aliasing filter acts on force and response
    alike and cancels in H1."""
    f = sdof_frf.frequency_hz
    w = 2 * np.pi * f
    H = -(w**2) / (K - w**2 * M + 1j * w * C)
    band = (f >= 1) & (f <= 400)
    err = np.abs(sdof_frf.H[0, 0, band] - H[band])
    assert err.max() < 1e-4 * np.abs(H).max()
    # y is not excited; −X is the same FRF with the opposite sign
    assert np.abs(sdof_frf.H[1, 0, band]).max() < 1e-12
    assert np.allclose(sdof_frf.H[2, 0], -sdof_frf.H[0, 0], rtol=0, atol=1e-15)
    assert np.allclose(sdof_frf.coherence[0, 0, band], 1.0, atol=1e-9)
    assert sdof_frf.kind == "accelerance"


def test_frf_uff_round_trip(tmp_path, sdof_frf):
    """Binary UFF58 stores doubles: bit-exact. ASCII writes 12 significant digits
    (%20.11e): relative 1e-11 of each FRF's peak."""
    small = sdof_frf.up_to(200.0)
    for binary, tol in ((True, 0.0), (False, 1e-11)):
        path = tmp_path / f"frf{int(binary)}.uff"
        write_uff(path, frf_datasets(small, binary=binary))
        back, records = read_uff(path)
        assert back is not None and records == []
        assert back.references == small.references and back.responses == small.responses
        assert back.kind == "accelerance"
        assert np.array_equal(back.frequency_hz, small.frequency_hz)
        peak = np.abs(small.H).max()
        assert np.abs(back.H - small.H).max() <= tol * peak


def test_time_uff_and_csv_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    recs = [
        TimeRecord(Channel(1, 3), "force", 1 / 1280, rng.standard_normal(64), Channel(1, 3), 1),
        TimeRecord(
            Channel(7, -2), "acceleration", 1 / 1280, rng.standard_normal(64), Channel(1, 3), 1
        ),
        TimeRecord(Channel(7, 1), "velocity", 1 / 1280, rng.standard_normal(64), None, 2),
    ]
    path = tmp_path / "t.uff"
    write_uff(path, time_datasets(recs, binary=True))
    frfs, back = read_uff(path)
    assert frfs is None and len(back) == 3
    for a, b in zip(recs, back, strict=True):
        assert (a.channel, a.quantity, a.reference, a.average) == (
            b.channel,
            b.quantity,
            b.reference,
            b.average,
        )
        assert b.dt == a.dt and np.array_equal(a.data, b.data)
    again = read_time_csv(time_csv(recs))
    for a, b in zip(recs, again, strict=True):
        assert (a.channel, a.quantity, a.reference, a.average) == (
            b.channel,
            b.quantity,
            b.reference,
            b.average,
        )
        assert np.array_equal(a.data, b.data)  # repr() of a float reads back exactly
        assert b.dt == pytest.approx(a.dt, rel=1e-12)


def test_frf_csv_round_trip_exact(sdof_frf):
    small = sdof_frf.up_to(50.0)
    back = read_frf_csv(frf_csv(small))
    assert np.array_equal(back.H, small.H) and np.array_equal(back.frequency_hz, small.frequency_hz)
    assert np.array_equal(back.coherence, small.coherence)
    assert back.responses == small.responses and back.kind == "accelerance"


def test_csv_magnitude_phase():
    text = "frequency_hz,mag(3+Y/1-Z),phase_deg(3+Y/1-Z)\n0,1,0\n1,2,90\n"
    back = read_frf_csv(text)
    assert back.references == (Channel(1, -3),) and back.responses == (Channel(3, 2),)
    assert np.allclose(back.H[0, 0], [1, 2j], atol=1e-15)


def _dataset(func_type, rsp_dir=1, k=0):
    return pyuff.prepare_58(
        func_type=func_type,
        rsp_node=2 + k,
        rsp_dir=rsp_dir,
        ref_node=1,
        ref_dir=3,
        data=np.array([1 + 1j, 2 + 0j, 3 - 1j]),
        x=np.array([0.0, 0.5, 1.0]),
        abscissa_spacing=1,
        abscissa_spec_data_type=18,
        ordinate_spec_data_type=12,
        orddenom_spec_data_type=13,
    )


def test_bad_uff_names_the_dataset(tmp_path):
    path = tmp_path / "bad.uff"
    write_uff(path, [_dataset(4), _dataset(4, k=1), _dataset(2, k=2), _dataset(4, rsp_dir=4, k=3)])
    with pytest.raises(DataError) as err:
        read_uff(path)
    assert [str(i) for i in err.value.issues] == [
        "dataset 3: function type 2 not supported (1, 4 or 6)",
        "dataset 4: response direction 4 not supported (±1, ±2, ±3)",
    ]


def test_not_a_universal_file(tmp_path):
    path = tmp_path / "x.uff"
    path.write_text("hello\nworld\n")
    with pytest.raises(DataError, match="no dataset 58"):
        read_uff(path)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("frequency_hz,re(2+X/1+Z),im(2+X/1+Z)\n0,1,2\n1,1\n", "line 3: expected 3 columns, got 2"),
        (
            "# c\nfrequency_hz,re(2+X/1+Z),im(2+X/1+Z)\n0,1,x\n",
            "line 3: column 3: 'x' is not a finite number",
        ),
        (
            "frequency_hz,re(2+X/1+Z)\n0,1\n",
            "line 1: FRF 2+X/1+Z needs re and im, or mag and phase_deg",
        ),
        (
            "frequency_hz,re(2+W/1+Z),im(2+X/1+Z)\n0,1,1\n",
            "line 1: column 2: 're(2+W/1+Z)' is not re|im|mag|phase_deg|coh(…)",
        ),
        ("freq,re(2+X/1+Z),im(2+X/1+Z)\n0,1,1\n", "line 1: first column must be frequency_hz"),
        ("frequency_hz,re(2+X/1+Z),im(2+X/1+Z)\n1,1,1\n0,1,1\n", "line 3: frequency must increase"),
        ("frequency_hz,re(2+X/1+Z),im(2+X/1+Z)\n", "line 2: no data rows"),
    ],
)
def test_bad_frf_csv_names_the_line(text, message):
    with pytest.raises(DataError) as err:
        read_frf_csv(text)
    assert str(err.value.issues[0]) == message


def test_bad_time_csv_names_the_line():
    with pytest.raises(DataError, match=r"line 4: time_s must be evenly spaced"):
        read_time_csv("time_s,acc(1+X)\n0,1\n0.1,2\n0.3,3\n")
    with pytest.raises(DataError, match=r"line 1: column 2: 'accel\(1\+X\)' is not"):
        read_time_csv("time_s,accel(1+X)\n0,1\n0.1,2\n")


def test_h1_needs_force():
    rec = [TimeRecord(Channel(1, 1), "acceleration", 0.01, np.zeros(8), Channel(1, 1))]
    with pytest.raises(DataError, match="no force record"):
        h1(rec)
