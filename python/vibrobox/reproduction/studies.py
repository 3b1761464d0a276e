"""The sweeps of the reproduction of McNamara & Falcon, PRE 71, 031302 (2005).

Every figure and parameter study of the paper is a list of :class:`~vibrobox.sweep.SweepSpec`
built here from a :class:`Scale` (the full reproduction, or the reduced ``--quick`` one). The
base of every sweep is the paper's bed (``Config.default()``: 2 mm disks, m = 3e-5 kg,
L = 20 cm, A = 25 mm, h - h0 = 15 mm, g = 9.8, r(v) with r0 = 0.95, v0 = 0.3 m/s, t_c = 1e-5 s)
with the run lengths of the scale; each sweep changes only what its figure changes. Points with
the same resolved config are the same point, so Fig. 4(c, d) reuse the runs of Fig. 2(c, b), the
15 mm curve of the gap study reuses Fig. 2(b), and so on.

Run lengths (``docs/reproduction.md``, "Run lengths"): warm-up 50 periods, measurement 200
periods, 32 samples per period, 20 blocks. The convergence study shows the transient is over
within about 10 periods and that 200 periods give standard errors below 2 % at the
representative points (except in the clustered states of constant r = 0.7, where the pressure
itself fluctuates by tens of percent from one period to the next).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from vibrobox.config import Config
from vibrobox.sweep import SweepSpec

__all__ = [
    "FREQUENCIES",
    "FULL",
    "QUICK",
    "R07",
    "R095",
    "R_V",
    "TARGETS",
    "Scale",
    "sweeps_for",
]

#: f = 10, 12, ..., 30 Hz: the paper's frequencies for Fig. 2 and the exponent fits.
FREQUENCIES = [float(f) for f in range(10, 31, 2)]

#: The three restitution laws of Fig. 2, as overrides.
R_V: dict[str, Any] = {"collisions.law": "mcnamara-falcon"}
R095: dict[str, Any] = {"collisions.law": "constant", "collisions.restitution": 0.95}
R07: dict[str, Any] = {"collisions.law": "constant", "collisions.restitution": 0.7}


@dataclass(frozen=True)
class Scale:
    """How big the reproduction is.

    Attributes:
        name: ``"full"`` or ``"quick"``.
        warmup_periods, measure_periods: run lengths of every point (in piston periods).
        layers: n for Fig. 2 and Fig. 4.
        study_layers: n for the parameter studies (gap, rough, width, gamma); a subset of
            ``layers`` so that their reference curves are Fig. 2's runs.
        frequencies: f for Fig. 2 and the exponent fits [Hz].
        study_frequencies: f for the parameter studies [Hz].
        fig4_layers: n for Fig. 4.
        convergence_periods: length of the convergence runs (from t = 0, no warm-up).
        tc_periods: measurement length of the t_c study's runs.
    """

    name: str
    warmup_periods: float
    measure_periods: float
    layers: tuple[float, ...]
    study_layers: tuple[float, ...]
    frequencies: tuple[float, ...]
    study_frequencies: tuple[float, ...]
    fig4_layers: tuple[float, ...]
    convergence_periods: float
    tc_periods: float

    def base(self, **overrides: Any) -> Config:
        """The paper's bed with this scale's run lengths and the given dotted overrides."""
        cfg = Config.default().with_overrides({
            "seed": 1,
            "run.warmup_periods": float(self.warmup_periods),
            "run.measure_periods": float(self.measure_periods),
            "run.samples_per_period": 32,
            "run.blocks": 20,
        })
        return cfg.with_overrides(overrides) if overrides else cfg


FULL = Scale(
    name="full",
    warmup_periods=50, measure_periods=200,
    layers=(0.1, 0.2, 0.3, 0.5, 0.7, 0.85, 1.0, 1.2, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0, 6.0,
            7.0, 8.0),
    study_layers=(0.1, 0.3, 0.5, 0.7, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0),
    frequencies=tuple(FREQUENCIES),
    study_frequencies=(10.0, 20.0, 30.0),
    fig4_layers=(0.1, 0.2, 0.3, 0.5, 0.7, 0.85, 1.0, 1.2, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0,
                 6.0, 7.0, 8.0),
    convergence_periods=2000,
    tc_periods=800,
)

QUICK = Scale(
    name="quick",
    warmup_periods=20, measure_periods=100,
    layers=(0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0),
    study_layers=(0.5, 1.0, 2.0, 4.0),
    frequencies=(10.0, 20.0, 30.0),
    study_frequencies=(20.0,),
    fig4_layers=(0.5, 1.0, 2.0),
    convergence_periods=200,
    tc_periods=100,
)


def _grid(**axes: Any) -> dict[str, list[Any]]:
    return {key.replace("__", "."): list(values) for key, values in axes.items()}


def fig2_sweeps(s: Scale) -> list[SweepSpec]:
    """Fig. 2(b, c, d): P(n) for f = 10..30 Hz, g = 9.8, h - h0 = 15 mm; r(v), 0.95, 0.7."""
    out = []
    for tag, law, panel in (("rv", R_V, "b"), ("r095", R095, "c"), ("r07", R07, "d")):
        out.append(SweepSpec(
            name=f"fig2-{tag}", base=s.base(**law),
            grid=_grid(system__layers=s.layers, piston__frequency=s.frequencies),
            description=f"Fig. 2({panel}): lid pressure against n, one curve per frequency"))
    return out


def fig4_sweeps(s: Scale) -> list[SweepSpec]:
    """Fig. 4(a)-(d): the 11 frequencies at each n, g = 0 or 9.8, r = 0.95 or r(v)."""
    freqs = FREQUENCIES  # the fits always use the paper's 11 frequencies
    out = []
    for panel, g, tag, law in (("a", 0.0, "g0-r095", R095), ("b", 0.0, "g0-rv", R_V),
                               ("c", 9.8, "g98-r095", R095), ("d", 9.8, "g98-rv", R_V)):
        out.append(SweepSpec(
            name=f"fig4{panel}-{tag}", base=s.base(**law, **{"system.gravity": g}),
            grid=_grid(system__layers=s.fig4_layers, piston__frequency=freqs),
            description=f"Fig. 4({panel}): scaling exponents against n"))
    return out


def fig3_sweeps(s: Scale) -> list[SweepSpec]:
    """Fig. 3: n = 3, f = 30 Hz, g = 9.8; r(v) and r = 0.7; snapshots at the piston's lowest
    point."""
    return [SweepSpec(
        name="fig3", base=s.base(**{"system.layers": 3.0, "piston.frequency": 30.0,
                                    "output.snapshots": 4, "output.profile_bins": 60}),
        zips=({"collisions.law": ["mcnamara-falcon", "constant"],
               "collisions.restitution": [0.95, 0.7]},),
        description="Fig. 3: snapshots and profiles, r(v) against r = 0.7")]


def gap_sweeps(s: Scale) -> list[SweepSpec]:
    """Sec. III C: P(n) for h - h0 = 5, 10, 15, 25, 50 mm, r(v)."""
    gaps = [0.005, 0.010, 0.015, 0.025, 0.050] if s.name == "full" else [0.005, 0.015, 0.050]
    return [SweepSpec(
        name="gap", base=s.base(**R_V),
        grid=_grid(boundary__lid_gap=gaps, system__layers=s.study_layers,
                   piston__frequency=s.study_frequencies),
        description="Sec. III C: the lid gap h - h0")]


def rough_sweeps(s: Scale) -> list[SweepSpec]:
    """Sec. III C: P(n) for r = 0.95 and r_t = -1, -0.5, 0, 0.5, 1 (rotating disks)."""
    rts = [-1.0, -0.5, 0.0, 0.5, 1.0] if s.name == "full" else [-1.0, 0.0, 1.0]
    return [SweepSpec(
        name="rough", base=s.base(**R095),
        grid=_grid(collisions__tangential_restitution=rts, system__layers=s.study_layers,
                   piston__frequency=s.study_frequencies),
        description="Sec. III C: rough disks, tangential restitution r_t")]


def width_sweeps(s: Scale) -> list[SweepSpec]:
    """Sec. II B: P(n) for L = 10, 20, 40 cm, r(v)."""
    widths = [0.10, 0.20, 0.40]
    return [SweepSpec(
        name="width", base=s.base(**R_V),
        grid=_grid(system__width=widths, system__layers=s.study_layers,
                   piston__frequency=s.study_frequencies),
        description="Sec. II B: the box width L")]


def gamma_sweeps(s: Scale) -> list[SweepSpec]:
    """Sec. III C: the same V with f x 10 and A / 10 (Gamma ten times larger), r(v).

    The runs keep the reference's lengths in seconds (10x the periods), so that both sides of
    the comparison average over the same time."""
    freqs = [10 * f for f in (FREQUENCIES if s.name == "full" else s.study_frequencies)]
    base = s.base(**R_V, **{"piston.amplitude": 0.0025,
                            "run.warmup_periods": 10.0 * s.warmup_periods,
                            "run.measure_periods": 10.0 * s.measure_periods})
    return [SweepSpec(
        name="gamma", base=base,
        grid=_grid(system__layers=s.study_layers, piston__frequency=freqs),
        description="Sec. III C: f x 10, A / 10"),
        SweepSpec(
        name="gamma-reference", base=s.base(**R_V),
        grid=_grid(system__layers=s.study_layers, piston__frequency=[f / 10 for f in freqs]),
        description="Sec. III C: the reference points (Fig. 2(b))")]


#: The 3D boxes of ``dim3``: 2 cm x 2 cm (10 d x 10 d, 100 spheres per layer), periodic in x
#: and y, and a larger one, 3 cm x 3 cm (225 per layer), to check that the box size changes
#: nothing that matters.
DIM3_BOX = 0.02
DIM3_CHECK_BOX = 0.03
#: The n and f of the box-size check (those of the scale's Fig. 4 layers among them).
DIM3_CHECK_LAYERS = (0.5, 1.0, 2.0, 4.0)
DIM3_CHECK_FREQUENCIES = (10.0, 20.0, 30.0)


def dim3_sweeps(s: Scale) -> list[SweepSpec]:
    """Beyond the paper: Fig. 2(b) and Fig. 4(d) in 3D (spheres, r(v), g = 9.8, A = 25 mm, the
    lid 15 mm above the bed at rest), at the 11 frequencies and Fig. 4's n; and the same at
    three n and f in a larger box."""
    three_d = {**R_V, "system.dimensions": 3}
    check = [n for n in s.fig4_layers if n in DIM3_CHECK_LAYERS] or list(s.fig4_layers)
    return [SweepSpec(
        name="dim3-rv", base=s.base(**three_d, **{"system.width": DIM3_BOX}),
        grid=_grid(system__layers=s.fig4_layers, piston__frequency=FREQUENCIES),
        description="3D: Fig. 2(b) and Fig. 4(d) with spheres in a 2 cm x 2 cm box"),
        SweepSpec(
        name="dim3-box", base=s.base(**three_d, **{"system.width": DIM3_CHECK_BOX}),
        grid=_grid(system__layers=check, piston__frequency=DIM3_CHECK_FREQUENCIES),
        description="3D: the box-size check, 3 cm x 3 cm")]


def waveform_sweeps(s: Scale) -> list[SweepSpec]:
    """Beyond the paper: Fig. 2(b) and Fig. 4(d) (r(v), g = 9.8) on the sine piston, at the
    paper's A and f (a gentler drive: V = π A f against 4 A f) and at the same peak speed V
    (f scaled by 4/π). The two-parabola reference is Fig. 4(d)'s sweep, on the same grid."""
    sine = {**R_V, "piston.waveform": "sine"}
    same_v = [f * 4.0 / math.pi for f in FREQUENCIES]
    return [SweepSpec(
        name="waveform-sine", base=s.base(**sine),
        grid=_grid(system__layers=s.fig4_layers, piston__frequency=FREQUENCIES),
        description="the sine piston at the paper's A and f"),
        SweepSpec(
        name="waveform-sine-v", base=s.base(**sine),
        grid=_grid(system__layers=s.fig4_layers, piston__frequency=same_v),
        description="the sine piston at the paper's peak speeds (f x 4/pi)"),
        SweepSpec(
        name="waveform-reference", base=s.base(**R_V, **{"system.gravity": 9.8}),
        grid=_grid(system__layers=s.fig4_layers, piston__frequency=FREQUENCIES),
        description="the two-parabola piston (Fig. 4(d)'s points)")]


#: The representative points of the t_c study and of the convergence study, as overrides.
REPRESENTATIVE: dict[str, dict[str, Any]] = {
    "rv-n1-f20": {**R_V, "system.layers": 1.0, "piston.frequency": 20.0},
    "rv-n4-f20": {**R_V, "system.layers": 4.0, "piston.frequency": 20.0},
    "rv-n8-f30": {**R_V, "system.layers": 8.0, "piston.frequency": 30.0},
    "r095-n4-f20": {**R095, "system.layers": 4.0, "piston.frequency": 20.0},
    "r07-n3-f30": {**R07, "system.layers": 3.0, "piston.frequency": 30.0},
    "g0-rv-n4-f20": {**R_V, "system.layers": 4.0, "piston.frequency": 20.0,
                     "system.gravity": 0.0},
    "g0-r095-n1-f20": {**R095, "system.layers": 1.0, "piston.frequency": 20.0,
                       "system.gravity": 0.0},
}

CONTACT_TIMES = [1e-6, 1e-5, 1e-4]


def _zip_points(points: dict[str, dict[str, Any]]) -> dict[str, list[Any]]:
    """The representative points as one zip group (missing keys take the base's values)."""
    keys = ["collisions.law", "collisions.restitution", "system.layers", "piston.frequency",
            "system.gravity"]
    defaults = {"collisions.restitution": 0.95, "system.gravity": 9.8}
    return {k: [p.get(k, defaults.get(k)) for p in points.values()] for k in keys}


def tc_sweeps(s: Scale) -> list[SweepSpec]:
    """The TC model's contact time t_c = 1e-6, 1e-5, 1e-4 s at the representative points, with
    longer runs (``tc_periods``) so that shifts of a few percent are resolved."""
    points = REPRESENTATIVE if s.name == "full" else {
        k: REPRESENTATIVE[k] for k in ("rv-n1-f20", "rv-n4-f20", "r07-n3-f30")}
    base = s.base(**{"run.measure_periods": float(s.tc_periods)})
    specs = [SweepSpec(name="tc", base=base,
                       grid=_grid(collisions__contact_time=CONTACT_TIMES),
                       zips=(_zip_points(points),),
                       description="the TC model's contact time")]
    if s.name == "full":
        # Does the dense r(v) bed converge as t_c -> 0? One more decade down, where it moved.
        dense = {k: REPRESENTATIVE[k] for k in ("rv-n4-f20", "rv-n8-f30")}
        specs.append(SweepSpec(name="tc-small", base=base,
                               grid=_grid(collisions__contact_time=[1e-7]),
                               zips=(_zip_points(dense),),
                               description="t_c = 1e-7 s at the dense r(v) points"))
    return specs


def convergence_sweeps(s: Scale) -> list[SweepSpec]:
    """Long runs from t = 0 (no warm-up) at the representative points: the transient and the
    statistical error against measurement length come from their time series."""
    points = REPRESENTATIVE if s.name == "full" else {
        k: REPRESENTATIVE[k] for k in ("rv-n1-f20", "r07-n3-f30")}
    base = s.base(**{"run.warmup_periods": 0.0,
                     "run.measure_periods": float(s.convergence_periods)})
    return [SweepSpec(name="convergence", base=base, zips=(_zip_points(points),),
                      description="run lengths: transient and error against length")]


#: The targets of ``vibrobox reproduce``, in the order ``all`` runs them, with their sweeps.
TARGETS: dict[str, Any] = {
    "fig1": lambda s: [],
    "fig2": fig2_sweeps,
    "fig4": fig4_sweeps,
    "fig3": fig3_sweeps,
    "convergence": convergence_sweeps,
    "tc": tc_sweeps,
    "gap": gap_sweeps,
    "width": width_sweeps,
    "rough": rough_sweeps,
    "gamma": gamma_sweeps,
    "dim3": dim3_sweeps,
    "waveform": waveform_sweeps,
}


def sweeps_for(target: str, scale: Scale) -> list[SweepSpec]:
    """The sweeps of one target at one scale."""
    return TARGETS[target](scale)
