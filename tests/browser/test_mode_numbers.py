"""One mode number in every view: the resonance verdict's mode is the Modes
table's row of the same frequency, and the frequency chart's axis and hover use the table's
numbers."""

from __future__ import annotations

import re

from playwright.sync_api import expect

from .conftest import open_view, wait_chart


def test_verdict_mode_is_the_modes_table_row_of_that_frequency(page, server, machine, api):
    open_view(page, "operating")
    verdict = page.locator("#op-zones-verdict-text")
    expect(verdict).to_contain_text("excites mode")
    text = verdict.inner_text()
    # the verdict's words are the server's, not composed again in the browser
    served = api.post(f"{server}/api/machines/{machine['id']}/resonance-zones", json={}).json()
    assert text == served["verdict"]
    found = re.search(r"excites mode (\d+) \(([\d.]+) Hz", text)
    assert found, text
    number, f_verdict = int(found[1]), float(found[2])
    # FD-3 at nominal speed: the spindle's 1× lies in the band of the 102.9 Hz bearing mode,
    # which has 2 rigid-body modes and 11 elastic ones below it: mode 14, not a list position
    assert number == 14

    open_view(page, "modes")
    row = page.locator(f"#modes-table tbody tr[data-mode='{number}']")
    expect(row).to_have_count(1)
    cells = row.locator("td").all_inner_texts()
    assert int(cells[0]) == number
    # the table's f_n (damped natural frequency) is the verdict's f_n, both to 2 decimals
    # in the verdict: they agree to its rounding, 0.005 Hz
    assert abs(float(cells[2]) - f_verdict) <= 0.005 + 1e-9
    # the row above in frequency is another number: the numbering is not a relabelled index
    rigid = page.locator("#modes-table tbody tr.rigid td:first-child").all_inner_texts()
    assert rigid == ["1", "2"]

    wait_chart(page, "frequency-chart", 2)
    chart = page.evaluate(
        "() => { const d = document.getElementById('frequency-chart');"
        " return { x: d.data[0].x, y: d.data[0].y, hover: d.data[0].hovertext,"
        " axis: d.layout.xaxis.title.text }; }"
    )
    assert "mode number" in chart["axis"]
    rows = page.locator("#modes-table tbody tr:not(.rigid)")
    table = {
        int(r.locator("td").nth(0).inner_text()): float(r.locator("td").nth(2).inner_text())
        for r in rows.all()
    }
    assert sorted(chart["x"]) == sorted(table)  # the elastic modes 3–18, as in the table
    for x, f, hover in zip(chart["x"], chart["y"], chart["hover"], strict=True):
        assert hover.startswith(f"mode {x}<br>")
        assert abs(f - table[x]) <= 0.0005 + 1e-9 * f  # the table shows f_n to 3 decimals
