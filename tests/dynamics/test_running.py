"""The running analysis's document: the numbers of the analysis it is made from (the
spectrum as √(PSD·Δf), the 1× as amplitudes and phases), read back to the same document,
and validated by the API's model made from it (an undocumented key refused)."""

import json
import math

import numpy as np
import pytest
from pydantic import ValidationError

from app.dynamics.measurement import FD3_MEASUREMENT_POINTS, parse_points, triaxial
from app.dynamics.running import RunningDocument, running_document
from app.dynamics.simulate import running_records
from app.dynamics.vibration import analyse_running
from app.schemas.alarms import RunningResultOut


@pytest.fixture(scope="module")
def analysed(fd3):
    pts = parse_points(list(FD3_MEASUREMENT_POINTS), fd3)
    recs = running_records(
        fd3, pts, triaxial(pts), 2850.0, fs=2560.0, duration_s=4.0, noise_rms=5e-3, seed=4
    )
    res = analyse_running(recs, fd3, pts)
    return res, running_document(res, fd3, pts)


def test_the_document_holds_the_analysis_numbers(analysed):
    res, doc = analysed
    assert doc.speed_rpm == res.speed_rpm and doc.speed_source == res.speed.source == "estimated"
    assert [c.velocity_rms_mm_s for c in doc.channels] == [
        c.velocity_rms_mm_s for c in res.channels
    ]
    worst = max(doc.channels, key=lambda c: c.velocity_rms_mm_s)
    assert (doc.worst_channel, doc.worst_zone) == (worst.channel, worst.zone)
    # the spectrum: RMS velocity per line, √(PSD·Δf) in mm/s, up to the band's top (exact:
    # the same arithmetic on the same numbers)
    f = res.frequency_hz
    keep = f <= res.band_hz[1]
    first = doc.channels[0].channel
    want = 1e3 * np.sqrt(res.velocity_psd[0][keep] * (f[1] - f[0]))
    assert doc.spectrum.frequency_hz == f[keep].tolist()
    assert doc.spectrum.velocity_rms_mm_s[first] == want.tolist()
    # the 1× at each record: the analysis's complex amplitude (m/s) as mm/s and degrees
    u = res.unbalance[0]
    one = doc.unbalance[0].channels[0]
    assert one.measured_mm_s == 1e3 * abs(u.measured[0])
    assert one.measured_phase_deg == pytest.approx(math.degrees(np.angle(u.measured[0])))


def test_the_document_reads_back_and_the_api_model_is_it(analysed):
    _, doc = analysed
    text = json.loads(json.dumps(doc.to_dict()))
    assert RunningDocument.from_dict(text) == doc
    assert RunningResultOut.model_validate(text).model_dump(mode="json") == text
    with pytest.raises(ValidationError):
        RunningResultOut.model_validate({**text, "unit": "mm/s"})  # an undocumented key
    # a result stored before speed_source existed still reads, its source from the flag
    old = {k: v for k, v in text.items() if k not in ("speed_source", "speed_message")}
    assert RunningResultOut.model_validate(old).speed_source == "estimated"
