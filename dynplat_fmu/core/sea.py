"""The irregular sea behind the BaseMotion FMU's sea mode: the JONSWAP spectrum and DNV-RP-C205's
gamma rule, the vessels' heave and pitch RAOs (the generic model, the box hull of Jensen, Mansour &
Olsen, an RAO table), directional spreading, and `IrregularSea`, which sends the waves through
them to the base point, Froude-scaled to the rig."""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .declare import check, quantity
from .motion import Motion, SineBank
from .raos import DEFAULT_HULL, GRAVITY, HEAD_SEAS, RAO_MODELS, RaoTable, box_hull_raos


@dataclass
class SeaRanges:
    """The IrregularSea settings with a range, each declared once (core/declare.py): the
    source checks them and the BaseMotion FMU's ports declare them (fmi/base_motion.py)."""
    froude_scale: float = quantity(58.0, "1", "Froude scale factor lambda (1 = full scale)", min=1.0)
    components: int = quantity(200, "1", "number of wave components", min=1)
    heave_significant_amplitude: float = quantity(
        0.020, "m", "target 2 RMS of the base heave at model scale (0 = from the RAO)", min=0.0)
    pitch_rms: float = quantity(math.radians(1.5), "rad", "target RMS of the base pitch (0 = from the RAO)", min=0.0)
    spreading_exponent: float = quantity(
        0.0, "1", "directional spreading cos^n(theta - heading) of DNV-RP-C205 §3.5.8, n > 0 (2: the cos^2 of "
        "IACS Rec. 34; larger is narrower), 0 long-crested; box hull and RAO table only", min=0.0)


def _jonswap_shape(x, gamma: float):
    """JONSWAP shape in x = omega/omega_p: x^-5 exp(-5/4 x^-4) gamma^r, sigma 0.07 / 0.09."""
    x = np.asarray(x, dtype=float)
    # Log form: x^-5 alone overflows long before the exponential has made the product 0.
    with np.errstate(divide="ignore", over="ignore"):
        pm = np.where(x > 0.0, np.exp(-5.0 * np.log(np.where(x > 0.0, x, 1.0))
                                      - 1.25 * np.where(x > 0.0, x, 1.0) ** -4.0), 0.0)
    sigma = np.where(x <= 1.0, 0.07, 0.09)
    return pm * gamma ** np.exp(-((x - 1.0) ** 2) / (2.0 * sigma ** 2))


@lru_cache(maxsize=32)
def _jonswap_shape_area(gamma: float) -> float:
    """Area under _jonswap_shape over x in (0, inf), to about 1e-16 relative.

    Composite 20-point Gauss-Legendre on 16 equal sub-intervals of each piece between the break
    points 0.2, 0.5, 0.9, 1.0, 1.1, 2.0 and 10 (they resolve the narrow peak and the kink of sigma
    at x = 1; below 0.2 the shape is < 1e-300), and on [10, inf) after x = 10/t, where the
    integrand 10 t^-2 shape(10/t) is smooth on t in (0, 1]. Numpy only: scipy.integrate would
    add scipy to the portable BaseMotion FMU (about 30 MB, issue 18). Half as many sub-intervals
    already agree with scipy's quad to 2e-16 relative (tests/core/test_base_motion.py).
    """
    nodes, weights = np.polynomial.legendre.leggauss(20)
    pieces = (0.2, 0.5, 0.9, 1.0, 1.1, 2.0, 10.0)
    parts = []
    for a, b in zip(pieces[:-1], pieces[1:]):
        edges = np.linspace(a, b, 17)
        half = 0.5 * np.diff(edges)[:, None]
        x = 0.5 * (edges[:-1] + edges[1:])[:, None] + half * nodes
        parts.append(float(np.sum(half * weights * _jonswap_shape(x, gamma))))
    t = 0.5 * (nodes + 1.0)
    parts.append(float(np.sum(0.5 * weights * _jonswap_shape(10.0 / t, gamma) * 10.0 / t ** 2)))
    return math.fsum(parts)


def jonswap_spectrum(omega, significant_wave_height: float, peak_period: float,
                     gamma: float = 3.3):
    """JONSWAP wave spectrum S(omega) in m^2 s/rad at angular frequencies omega (rad/s).

    S = alpha x^-5 exp(-5/4 x^-4) gamma^exp(-(x-1)^2 / (2 sigma^2)), x = omega/omega_p,
    omega_p = 2 pi / peak_period, sigma = 0.07 below and 0.09 above the peak. alpha is
    found by quadrature so that m0 = int S d omega = Hs^2/16 exactly for any gamma
    (gamma = 1 gives the Pierson-Moskowitz spectrum).

    Parameters
    ----------
    omega : float or array_like
        Angular frequencies, rad/s.
    significant_wave_height : float
        Hs, m (>= 0).
    peak_period : float
        Tp, s (> 0).
    gamma : float
        Peak enhancement factor (>= 1).

    Returns
    -------
    ndarray
        S(omega), m^2 s/rad.
    """
    if significant_wave_height < 0.0 or peak_period <= 0.0 or gamma < 1.0:
        raise ValueError("JONSWAP needs significant_wave_height >= 0 m, peak_period > 0 s "
                         "and gamma >= 1")
    omega_p = 2.0 * math.pi / peak_period
    shape = _jonswap_shape(np.asarray(omega, dtype=float) / omega_p, float(gamma))
    m0 = significant_wave_height ** 2 / 16.0
    return m0 * shape / (omega_p * _jonswap_shape_area(float(gamma)))


def dnv_peak_enhancement(significant_wave_height: float, peak_period: float) -> float:
    """JONSWAP's gamma for a sea state when no measured value is known, DNV-RP-C205 (2021)
    §3.5.5.5: 5 for Tp/sqrt(Hs) <= 3.6, exp(5.75 - 1.15 Tp/sqrt(Hs)) up to 5, 1 (Pierson-
    Moskowitz) beyond (the rule's dimensional ratio, s/sqrt(m)).

    Parameters
    ----------
    significant_wave_height : float
        Hs, m (<= 0 gives 1).
    peak_period : float
        Tp, s.

    Returns
    -------
    float
        gamma, 1 to 5.
    """
    if significant_wave_height <= 0.0:
        return 1.0
    ratio = peak_period / math.sqrt(significant_wave_height)
    if ratio <= 3.6:
        return 5.0
    if ratio < 5.0:
        return math.exp(5.75 - 1.15 * ratio)
    return 1.0


def _second_order(omega, natural_omega: float, damping_ratio: float):
    r = omega / natural_omega
    return 1.0 / (1.0 - r * r + 2j * damping_ratio * r)


def spreading_function(theta, exponent: float):
    """DNV-RP-C205 §3.5.8's directional spreading D(theta) = Gamma(1 + n/2) / (sqrt(pi) Gamma(1/2 +
    n/2)) cos^n(theta) for |theta| <= pi/2 (0 beyond), 1/rad, theta from the mean direction; its
    integral is 1. n = 2 is the cos^2 spreading of IACS Rec. 34.

    Parameters
    ----------
    theta : float or array_like
        Direction from the mean direction, rad.
    exponent : float
        The spreading exponent n.

    Returns
    -------
    ndarray
        D(theta), 1/rad.
    """
    theta = np.asarray(theta, dtype=float)
    n = float(exponent)
    norm = math.exp(math.lgamma(1.0 + n / 2.0) - math.lgamma(0.5 + n / 2.0)) / math.sqrt(math.pi)
    return np.where(np.abs(theta) <= 0.5 * math.pi, norm * np.abs(np.cos(theta)) ** n, 0.0)


def spreading_directions(rng: np.random.Generator, count: int, exponent: float) -> np.ndarray:
    """Directions drawn independently from spreading_function's D(theta), by the inverse of its
    cumulative distribution (tabulated at 0.01 deg steps).

    Parameters
    ----------
    rng : numpy.random.Generator
        The generator that draws them.
    count : int
        How many directions.
    exponent : float
        The spreading exponent n.

    Returns
    -------
    ndarray
        `count` directions, rad from the mean direction.
    """
    theta = np.linspace(-0.5 * math.pi, 0.5 * math.pi, 18_001)
    density = spreading_function(theta, exponent)
    cumulative = np.concatenate(([0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(theta))))
    return np.interp(rng.uniform(size=count), cumulative / cumulative[-1], theta)




class IrregularSea:
    """Irregular head-sea base motion: JONSWAP waves through heave and pitch RAOs.

    Wave model (full scale): deep-water waves from `heading`, zero forward speed (station
    keeping); long-crested, or short-crested with `spreading_exponent` n > 0: each wave then
    comes from its own direction heading + theta_k, drawn from DNV-RP-C205 §3.5.8's cos^n
    spreading (`spreading_function`) after the phases (one direction per frequency, so that the
    record stays Gaussian and ergodic; n = 2 the cos^2 of IACS Rec. 34). The band [0.5, 4] omega_p is split into `components` equal bands;
    each holds one wave of random frequency inside the band (so the record never repeats)
    and random phase eps_k, with amplitude a_k = sqrt(2 S(omega_k) d_omega) rescaled so
    that 4 sqrt(sum a_k^2/2) = Hs exactly. Wave k: eta(x, t) = a_k sin(omega_k t + k_k x
    + eps_k), k_k = omega_k^2/g, x forward from the centre of gravity (the base point).

    RAO models (`rao_model`): 0, "generic" (the `sea` scenario's; its limits below); 1, the box
    hull of Jensen, Mansour & Olsen (2004) with the main dimensions given (`box_hull_raos`; the
    default hull DEFAULT_HULL is the operability map's vessel); 2, a seakeeping code's table
    (`RaoTable`, the CSV text `rao_table`) at its reference point. `heading` (rad, pi head
    seas) selects the table's heading or sets the box hull's k_e; `base_point_x` (m full scale,
    forward) moves the heave from the RAOs' reference point (the centre of gravity for models 0
    and 1) to the base point: y = heave + x pitch (linear; a height above it changes surge only).

    The generic model (a rigid hull of waterline length L that quasi-statically follows the
    least-squares fit of the wave along its length, times a second-order dynamic response):
      heave RAO = sin(u)/u                     * H(omega; T_heave, zeta_heave)
      pitch RAO = i k 3 (sin u - u cos u)/u^3  * H(omega; T_pitch, zeta_pitch)  (rad/m)
    with u = k L/2 and H = 1/(1 - r^2 + 2 i zeta r), r = omega T_n/(2 pi). For long waves
    (u -> 0) heave -> wave elevation and pitch -> wave slope k a (bow up where the wave
    rises ahead); short waves average out along the hull. The default natural periods
    T_n = 2.22 sqrt(L/g) (5.0 s for 50 m) follow from T = 2 pi sqrt((1 + a33/m)(C_B/C_WP) d/g)
    with added mass a33 = m, C_B/C_WP = 0.75 and draft d = L/12. Its limits: head seas only, no
    forward speed, hull shape or heave-pitch coupling, and a heave RAO above 1 at long periods
    (1.06 to 1.08 at 10 to 15 s, where a real hull stays at or below 1) and a pitch peak of 5.9
    deg/m at 6.2 s against the box hull's 3.5 deg/m at 6.7 s for L 50, B 12, T 4.17, C_B 0.65:
    meant for realistic spectra at the rig (its output targets set the statistics), not for
    seakeeping predictions.
    Pitch is the base pitch phi with the platform's actuator 2 toward the bow.

    Froude scaling by lambda: lengths / lambda, frequencies * sqrt(lambda), times
    / sqrt(lambda), angles unchanged. All inputs are full scale except the two targets,
    which set the output (model-scale) statistics exactly, analytically from the
    component amplitudes, when > 0; the RAOs then give only the spectral shape.

    Defaults are this product's `sea` scenario: Hs 2.5 m, Tp 8 s, gamma 3.3, a 50 m
    vessel at 1:58 (peak 6.0 rad/s at the rig), heave significant amplitude 20 mm, pitch
    1.5 deg RMS.

    Parameters
    ----------
    significant_wave_height : float
        Hs in m (full scale).
    peak_period : float
        Tp in s (full scale).
    gamma : float
        JONSWAP peak enhancement (1 = Pierson-Moskowitz).
    vessel_length : float
        Waterline length L in m (full scale).
    froude_scale : float
        lambda >= 1 (1 = full scale).
    seed : int
        Seed of the numpy Generator that draws frequencies, then phases.
    components : int
        Number of wave components N.
    heave_significant_amplitude : float
        Target 2 RMS(y) in m at model scale; 0 = from the RAO.
    pitch_rms : float
        Target RMS(phi) in rad; 0 = from the RAO.
    heave_natural_period, pitch_natural_period : float, optional
        T_n in s (full scale); None = default.
    heave_damping_ratio, pitch_damping_ratio : float
        zeta of the dynamic responses, 1.
    rao_model : int
        0 generic, 1 box hull (JMO), 2 RAO table.
    vessel_breadth, vessel_draft, block_coefficient : float
        The box hull's B_0 (m), T (m), C_B (1).
    heading : float
        Wave heading in rad (pi head seas, 0 following).
    rao_table : str
        The RAO table's CSV text (rao_model 2).
    base_point_x : float
        The base point forward of the RAOs' reference point, m full scale.
    spreading_exponent : float
        n of the directional spreading cos^n (0: long-crested).
    """

    # Discretised band in multiples of omega_p: 2e-9 of m0 lies below, 0.3 % (gamma 3.3) to
    # 0.5 % (gamma 1) above; the normalisation to Hs gives that energy back to the band.
    BAND = (0.5, 4.0)

    def __init__(self, *, significant_wave_height: float = 2.5, peak_period: float = 8.0,
                 gamma: float = 3.3, vessel_length: float = 50.0,
                 froude_scale: float = SeaRanges.froude_scale, seed: int = 1,
                 components: int = SeaRanges.components,
                 heave_significant_amplitude: float = SeaRanges.heave_significant_amplitude,
                 pitch_rms: float = SeaRanges.pitch_rms,
                 heave_natural_period: float | None = None,
                 pitch_natural_period: float | None = None,
                 heave_damping_ratio: float = 0.25, pitch_damping_ratio: float = 0.2,
                 rao_model: int = 0, vessel_breadth: float = DEFAULT_HULL["breadth"],
                 vessel_draft: float = DEFAULT_HULL["draft"],
                 block_coefficient: float = DEFAULT_HULL["block_coefficient"], heading: float = HEAD_SEAS,
                 rao_table: str = "", base_point_x: float = 0.0,
                 spreading_exponent: float = SeaRanges.spreading_exponent):
        if vessel_length <= 0.0:
            raise ValueError(f"IrregularSea needs vessel_length > 0 m, not {vessel_length!r}")
        if rao_model not in RAO_MODELS:
            raise ValueError(f"IrregularSea: rao_model is 0 (generic), 1 (box hull) or 2 (RAO table), "
                             f"not {rao_model!r}")
        if not (vessel_breadth > 0.0 and vessel_draft > 0.0 and 0.0 < block_coefficient <= 1.0):
            raise ValueError(f"IrregularSea needs vessel_breadth > 0 m, vessel_draft > 0 m and 0 < block_coefficient "
                             f"<= 1, not {vessel_breadth!r}, {vessel_draft!r}, {block_coefficient!r}")
        if not (math.isfinite(heading) and math.isfinite(base_point_x)):
            raise ValueError(f"IrregularSea: heading and base_point_x must be finite, not {heading!r}, "
                             f"{base_point_x!r}")
        if rao_model == 0 and abs(heading - HEAD_SEAS) > 1e-9:
            raise ValueError(f"IrregularSea: the generic RAO model is for head seas (heading pi) only, not "
                             f"{math.degrees(heading):g} deg: use rao_model 1 or 2")
        if rao_model == 2 and not rao_table.strip():
            raise ValueError("IrregularSea: rao_model 2 needs the RAO table's CSV text in rao_table")
        check(SeaRanges(froude_scale, components, heave_significant_amplitude, pitch_rms, spreading_exponent),
              "IrregularSea:")
        if rao_model == 0 and spreading_exponent > 0.0:
            raise ValueError("IrregularSea: the generic RAO model is for long-crested head seas only, not "
                             f"spreading_exponent {spreading_exponent!r}: use rao_model 1 or 2")
        default_period = 2.22 * math.sqrt(vessel_length / GRAVITY)
        self.significant_wave_height = float(significant_wave_height)
        self.peak_period = float(peak_period)
        self.gamma = float(gamma)
        self.vessel_length = float(vessel_length)
        self.froude_scale = float(froude_scale)
        self.seed = int(seed)
        self.components = int(components)
        self.heave_significant_amplitude = float(heave_significant_amplitude)
        self.pitch_rms = float(pitch_rms)
        self.heave_natural_period = float(heave_natural_period or default_period)
        self.pitch_natural_period = float(pitch_natural_period or default_period)
        self.heave_damping_ratio = float(heave_damping_ratio)
        self.pitch_damping_ratio = float(pitch_damping_ratio)
        self.rao_model = int(rao_model)
        self.vessel_breadth, self.vessel_draft = float(vessel_breadth), float(vessel_draft)
        self.block_coefficient, self.heading = float(block_coefficient), float(heading)
        self.base_point_x = float(base_point_x)
        self.spreading_exponent = float(spreading_exponent)
        self.table = RaoTable(rao_table) if self.rao_model == 2 else None

        rng = np.random.default_rng(self.seed)
        omega_p = 2.0 * math.pi / self.peak_period
        lo, hi = self.BAND[0] * omega_p, self.BAND[1] * omega_p
        d_omega = (hi - lo) / self.components
        omega = lo + (np.arange(self.components) + rng.uniform(size=self.components)) * d_omega
        phase = rng.uniform(0.0, 2.0 * math.pi, size=self.components)
        # drawn after the phases, so that a long-crested sea of a seed stays the same
        self.direction = (self.heading + spreading_directions(rng, self.components, self.spreading_exponent)
                          if self.spreading_exponent > 0.0 else self.heading)
        power = jonswap_spectrum(omega, self.significant_wave_height, self.peak_period,
                                 self.gamma) * d_omega
        if power.sum() > 0.0:
            power *= self.significant_wave_height ** 2 / 16.0 / power.sum()
        wave = np.sqrt(2.0 * power) * np.exp(1j * phase)  # full-scale m, complex

        if self.rao_model == 0:
            k = omega ** 2 / GRAVITY
            u = 0.5 * k * self.vessel_length
            heave = wave * np.sinc(u / math.pi) * _second_order(
                omega, 2.0 * math.pi / self.heave_natural_period, self.heave_damping_ratio)
            slope_fit = 3.0 * (np.sin(u) - u * np.cos(u)) / u ** 3  # -> 1 as u -> 0
            pitch = wave * 1j * k * slope_fit * _second_order(
                omega, 2.0 * math.pi / self.pitch_natural_period, self.pitch_damping_ratio)
        else:
            heave_rao, pitch_rao = self.raos(omega, self.direction)
            heave, pitch = wave * heave_rao, wave * pitch_rao
        if self.base_point_x:
            heave = heave + self.base_point_x * pitch   # full-scale m + m x rad

        heave = heave / self.froude_scale
        targets = self.heave_significant_amplitude > 0.0 or self.pitch_rms > 0.0
        if targets and not _rms(heave) > 0.0:
            raise ValueError("IrregularSea: a calm sea (Hs = 0) cannot be scaled to a target")
        if self.heave_significant_amplitude > 0.0:
            heave *= self.heave_significant_amplitude / (2.0 * _rms(heave))
        if self.pitch_rms > 0.0:
            pitch *= self.pitch_rms / _rms(pitch)

        self.omega = omega * math.sqrt(self.froude_scale)  # model-scale rad/s
        self.wave_amplitude = np.abs(wave) / self.froude_scale  # model-scale m
        self.heave_amplitude = heave  # complex, m: y = sum Im(Y_k exp(i omega_k t))
        self.pitch_amplitude = pitch  # complex, rad
        self._bank = SineBank(self.omega, heave, pitch)

    def raos(self, omega, heading=None):
        """(heave m/m, pitch rad/m) complex RAOs of the box hull or the table, at their reference point.

        Parameters
        ----------
        omega : float or array_like
            Full-scale wave angular frequencies, rad/s.
        heading : float or array_like, optional
            Wave heading beta, rad: one, or one per frequency; None: the sea's mean heading.
        """
        heading = self.heading if heading is None else heading
        if self.table is not None:
            return self.table.raos(omega, heading)
        return box_hull_raos(omega, self.vessel_length, self.vessel_breadth, self.vessel_draft,
                             self.block_coefficient, heading)

    def rms(self) -> tuple[float, float]:
        """Analytic RMS of the output heave (m) and pitch (rad)."""
        return _rms(self.heave_amplitude), _rms(self.pitch_amplitude)

    def evaluate(self, t: float) -> Motion:
        """Base motion at model-scale time t.

        Parameters
        ----------
        t : float
            Model-scale time, s.
        """
        return self._bank.evaluate(t)


def _rms(amplitudes) -> float:
    return float(np.sqrt(0.5 * np.sum(np.abs(amplitudes) ** 2)))
