"""Plotly figures, one module per analysis, each drawing the core's result (its typed result
where the core has one: FRF, unbalance, zones, Campbell). Imports only app.dynamics, plotly
and numpy.

- :mod:`.modal`: natural frequencies, the animated mode shape, a mode's energy by body;
- :mod:`.response`: free damped time histories;
- :mod:`.frf`: the Bode chart; :mod:`.unbalance` with :mod:`.zones`: velocity against
  speed, severity limits and resonance zones; :mod:`.transmitted`: forces into the floor;
  :mod:`.campbell`: the Campbell diagram;
- :mod:`.trend`: snapshots and the condition trend; :mod:`.compare`: frequency shifts and
  MAC of two snapshots; :mod:`.identification`: measured against identified frequencies;
- :mod:`.ema`: the stabilisation diagram; :mod:`.running`: spectrum and waterfall;
- :mod:`.design`: an isolator design's Campbell diagram before and after;
- :mod:`.document`: a figure's JSON text.

The services call the figures through this package (``figures.bode_figure``), the one
namespace a test watches to count what is drawn.
"""

from .campbell import campbell_figure
from .compare import compare_figure, mac_figure
from .design import design_campbell_figure
from .document import figure_json
from .ema import stabilisation_figure
from .frf import bode_figure
from .identification import identification_figure
from .modal import energy_figure, frequencies_figure, mode_figure
from .response import default_dofs, response_figure
from .running import spectrum_figure, waterfall_figure
from .transmitted import transmitted_figure
from .trend import snapshots_figure, trend_figure
from .unbalance import unbalance_figure
from .zones import zone_shapes

__all__ = [
    "bode_figure",
    "campbell_figure",
    "compare_figure",
    "default_dofs",
    "design_campbell_figure",
    "energy_figure",
    "figure_json",
    "frequencies_figure",
    "identification_figure",
    "mac_figure",
    "mode_figure",
    "response_figure",
    "snapshots_figure",
    "spectrum_figure",
    "stabilisation_figure",
    "transmitted_figure",
    "trend_figure",
    "unbalance_figure",
    "waterfall_figure",
    "zone_shapes",
]
