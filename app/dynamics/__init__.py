"""Pure numerical core: rigid bodies on spring-dampers (numpy/scipy only).

Library use::

    from app.dynamics import load_preset, modal_analysis, free_response
    fd3 = load_preset("fd3")
    result = modal_analysis(fd3)            # ModalResult; result.to_dict() is the JSON
    resp = free_response(fd3, {"frame.x": 1e-3}, {}, t_end=2.0, samples=2001)

CLI: ``python -m app.dynamics modal --preset fd3`` (see ``--help``).
"""

from .assembly import DENSE_MAX_DOF, ElementOperator, SystemMatrices, assemble, element_operator
from .condition import apply_condition
from .modal import ModalResult, modal_analysis, undamped_modes
from .model import DOF_NAMES, Body, Element, Issue, Machine, ModelError, load_preset
from .presets import preset_dict, preset_names
from .response import ResponseResult, free_response

__all__ = [
    "DENSE_MAX_DOF",
    "DOF_NAMES",
    "Body",
    "Element",
    "ElementOperator",
    "Issue",
    "Machine",
    "ModalResult",
    "ModelError",
    "ResponseResult",
    "SystemMatrices",
    "apply_condition",
    "assemble",
    "element_operator",
    "free_response",
    "load_preset",
    "modal_analysis",
    "preset_dict",
    "preset_names",
    "undamped_modes",
]
