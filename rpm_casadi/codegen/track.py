"""The tracking step of the C package: ``rpm_<m>_track_step`` and its state struct ``rpm_track_state``.

The computed torque and the split are the generated functions of the package
(``rpm_forces``, ``rpm_forces_bounded``, ... of :data:`~rpm_casadi.distribution.methods.CLOSED_FORM_METHODS`:
tau = M qdd_cmd + C qd + G inside each, from the model, never hand-written). Around them a small
hand-written C wrapper (``templates/track_step.c.in``) keeps the error integral, forms the command,
bisects the feedback scale on a saturated sample, clips and flags: the law of
:class:`rpm_casadi.TrackingController`, operation for operation, so the two agree to rounding.
Every split method of the controller is exported (``RPM_TRACK_PINV``, ``RPM_TRACK_EXACT``,
``RPM_TRACK_MAX_MARGIN``, ``RPM_TRACK_MIN_MAX``, ``RPM_TRACK_ZERO_REACTION``, the values
:data:`TRACK_METHODS` gives).

The parametric package (``rpm-casadi codegen --parametric``) has the same step; its splits take the
parameter vector ``p`` as their last input, so the state struct carries ``p[np]`` as its last field,
which ``rpm_track_init`` fills with the nominal parameters (a fitted set is copied in after it).

The constants of the law live here (the C package and the Python controller share them).
"""

from __future__ import annotations

import math
import re
import string
from collections.abc import Iterable, Sequence
from importlib import resources

from .._version import __version__
from ..description.modes import OPERATION_MODES, get_mode
from ..distribution.methods import CLOSED_FORM_METHODS
from .functions import EXPORT_SPECS

__all__ = ["BISECTIONS", "DEFAULT_WN", "DEFAULT_ZETA", "TRACK_METHODS", "TRACK_STEP_RETURNS", "track_step_name",
           "track_texts", "with_track_step"]

#: Default natural frequency [rad/s] (2 pi x 20 Hz) and damping ratio of the error dynamics.
DEFAULT_WN = 2 * math.pi * 20.0
DEFAULT_ZETA = 1.0
#: Halvings of the feedback scale on a saturated sample (resolution 2^-BISECTIONS).
BISECTIONS = 12

#: Split method name -> value of ``rpm_track_state.method`` (macro ``RPM_TRACK_<NAME>``).
TRACK_METHODS = {m.name: k for k, m in enumerate(CLOSED_FORM_METHODS)}

#: Return values of ``rpm_<m>_track_step``.
TRACK_STEP_RETURNS = {0: "success", 1: "RPM_TRACK_NOT_FINITE: the forces are not finite (out of reach or singular)",
                      2: "RPM_TRACK_BAD_METHOD: method is not an RPM_TRACK_* split value"}

_SIGNATURE = ("int {name}(rpm_track_state* s, const casadi_real* q, const casadi_real* qd, "
              "const casadi_real* q_ref, const casadi_real* qd_ref, const casadi_real* qdd_ref, casadi_real* f)")


#: Exported split -> whether its second output is ``feasible`` (else the step compares f with the bounds).
_REPORTS_FEASIBLE = {spec.base: spec.outputs[-1][0] == "feasible" for spec in EXPORT_SPECS}
#: Exported function -> its number of inputs before ``p`` (the index of ``p`` in the parametric package).
_INPUTS = {spec.base: len(spec.inputs) for spec in EXPORT_SPECS}


def track_step_name(mode: str) -> str:
    """The C name of the step of ``mode``: ``rpm_1r2t_track_step`` or ``rpm_2r1t_track_step``."""
    return f"rpm_{get_mode(mode).slug}_track_step"


def _macro(method: str) -> str:
    return "RPM_TRACK_" + method.upper().replace("-", "_")


def _template(name: str) -> str:
    return resources.files(__package__).joinpath("templates").joinpath(name).read_text(encoding="utf-8")


def _work_sizes(h_text: str, modes: Iterable[str]) -> dict[str, int]:
    """The largest work of the splits, from the header's ``<name>_SZ_*`` macros (at least 6 args, 2 results)."""
    names = {f"{m.export_name}_{get_mode(mode).slug}" for m in CLOSED_FORM_METHODS for mode in modes}
    sizes = {"ARG": 6, "RES": 2, "IW": 1, "W": 1}
    for name, kind, value in re.findall(r"#define (\w+)_SZ_(ARG|RES|IW|W) (\d+)", h_text):
        if name in names:
            sizes[kind] = max(sizes[kind], int(value))
    return sizes


def _parametric_texts(p0: Sequence[float] | None) -> dict[str, str]:
    """The template pieces that pass ``s->p`` to the splits of the parametric package (all empty without ``p0``)."""
    if p0 is None:
        return {"pin_param": "", "pin_arg": "", "param_arg": "", "param_field": "", "param_init": "",
                "param_default": ""}
    n = len(p0)
    values = ", ".join(repr(float(v)) for v in p0)
    return {"pin_param": ", int pin", "pin_arg": ", pin", "param_arg": "  arg[pin] = s->p;\n",
            "param_field": f"  casadi_real p[{n}];        /* the mechanism parameters, the order of p above [SI] */\n",
            "param_init": (f"  {{\n    static const casadi_real p0[{n}] = {{{values}}};\n"
                           f"    for (i = 0; i < {n}; ++i) {{\n      s->p[i] = p0[i];\n    }}\n  }}\n"),
            "param_default": ", p the nominal parameters"}


def track_texts(h_text: str, basename: str, modes: Iterable[str] = OPERATION_MODES, *,
                p0: Sequence[float] | None = None) -> tuple[str, str]:
    """The C source appended to the package's ``.c`` file and the declarations added to its header.

    ``h_text`` is the generated header (its work-size macros size the step's stack buffers).
    ``p0``, shape (np,) [SI]: the parametric package's nominal parameter vector (its splits take
    ``p`` as their last input, the step passes ``s->p``); None for the baked-in package.
    """
    modes = tuple(modes)
    sizes = _work_sizes(h_text, modes)
    param = _parametric_texts(p0)
    macros = "\n".join(f"#define {_macro(name)} {k}" for name, k in TRACK_METHODS.items())
    decls, defs = [], []
    for mode in modes:
        slug = get_mode(mode).slug
        name = track_step_name(mode)
        decls.append(f"/* One sample in {get_mode(mode).name}: q, qd the measured state, q_ref, qd_ref, qdd_ref the "
                     "reference (3 each,\n   SI), f[4] the forces [N, N, N, N m]; returns 0, RPM_TRACK_NOT_FINITE or "
                     "RPM_TRACK_BAD_METHOD. */\n" + _SIGNATURE.format(name=name) + ";")
        cases = []
        for m in CLOSED_FORM_METHODS:
            flag = int(_REPORTS_FEASIBLE[m.export_name])
            pin = f", {_INPUTS[m.export_name]}" if p0 is not None else ""
            cases.append(f"    case {_macro(m.name)}:\n      return rpm_track_run({m.export_name}_{slug}, {flag}{pin}, "
                         "s, q, qd, q_ref, qd_ref, qdd_ref, f);")
        defs.append(_SIGNATURE.format(name=name) + " {\n  switch (s->method) {\n" + "\n".join(cases)
                    + "\n    default:\n      return RPM_TRACK_BAD_METHOD;\n  }\n}\n")
    values = {"basename": basename, "version": __version__, "bisections": BISECTIONS,
              "default_wn": f"{DEFAULT_WN:.6g}", "default_zeta": f"{DEFAULT_ZETA:g}",
              "default_wn_c": repr(DEFAULT_WN), "default_zeta_c": repr(DEFAULT_ZETA),
              "sz_arg": sizes["ARG"], "sz_res": sizes["RES"], "sz_iw": sizes["IW"], "sz_w": sizes["W"],
              "method_macros": macros, "step_declarations": "\n".join(decls), "step_definitions": "\n".join(defs),
              **param}
    fill = {k: str(v) for k, v in values.items()}
    c_text = string.Template(_template("track_step.c.in")).substitute(fill)
    h_decl = string.Template(_template("track_step.h.in")).substitute(fill)
    return c_text, h_decl


def with_track_step(c_text: str, h_text: str, basename: str, *, modes: Iterable[str] = OPERATION_MODES,
                    p0: Sequence[float] | None = None) -> tuple[str, str]:
    """The package's C source and header with the tracking step appended (:func:`track_texts`).

    The declarations go inside the header's ``extern "C"`` block (or before its final guard).
    """
    track_c, track_h = track_texts(h_text, basename, modes, p0=p0)
    at = h_text.rfind('#ifdef __cplusplus\n} /* extern "C" */')  # inside CasADi's extern "C" block
    at = at if at >= 0 else h_text.rindex("#endif /* RPM_CASADI_GEN_H */")
    return c_text + track_c, h_text[:at] + track_h.lstrip("\n") + "\n" + h_text[at:]
