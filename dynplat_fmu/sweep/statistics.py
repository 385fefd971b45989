"""Short-term statistics of a stationary Gaussian response from its record's spectral moments:
significant amplitude, most probable maximum (MPM) over an exposure, the probability of
exceeding a level within it (Rice's upcrossing rate, Poisson upcrossings), and whether a record
is long enough to say so (its halves agree).

Why spectral moments and not the record's peaks: the statistic has to hold for an exposure
(3 h full scale) far longer than any record a sweep can afford (minutes). The moments
m0 = var(x) and m2 = var(dx/dt) of a few minutes of record converge like a variance (their
coefficient of variation falls as 1/sqrt(record length)), while the largest peak of a short
record is one draw of an extreme; the Rayleigh MPM from m0 and m2 extrapolates to the exposure
under the stated assumptions: a zero-mean-about-its-mean, narrow-band Gaussian process (linear
waves through a linear system). A residual that is not Gaussian (end stops, saturation) breaks
them; the end-stop probability then flags the cell anyway.

Symbols (DNV-RP-C205 §3.3 and §3.5): m_n = int omega^n S(omega) d omega, sigma = sqrt(m0),
T_z = 2 pi sqrt(m0/m2), N = exposure / T_z, MPM = sigma sqrt(2 ln N), significant amplitude
2 sigma (the mean of the highest third of the amplitudes of a narrow-band process).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Moments:
    """A record's mean, m0 = its variance about the mean and m2 = its derivative's variance
    (units of x^2 and x^2/s^2).

    Parameters
    ----------
    mean : float
        The record's mean, x's unit.
    m0 : float
        Its variance about the mean, x^2.
    m2 : float
        Its time derivative's variance, x^2/s^2.
    """
    mean: float
    m0: float
    m2: float

    @property
    def sigma(self) -> float:
        """The standard deviation sqrt(m0), x's unit."""
        return math.sqrt(self.m0)

    @property
    def zero_upcrossing_period(self) -> float:
        """T_z = 2 pi sqrt(m0/m2), s (inf for a record without motion)."""
        return 2.0 * math.pi * math.sqrt(self.m0 / self.m2) if self.m2 > 0 else math.inf


def moments(x: np.ndarray, x_dot: np.ndarray) -> Moments:
    """The moments of a record `x` and its time derivative `x_dot`, sampled alike (the plant's
    exact derivative where it is recorded: a difference quotient would filter m2).

    Parameters
    ----------
    x : ndarray
        The record.
    x_dot : ndarray
        Its time derivative, x's unit per s, sampled at the same instants.
    """
    x, x_dot = np.asarray(x, float), np.asarray(x_dot, float)
    return Moments(float(np.mean(x)), float(np.var(x)), float(np.var(x_dot)))


def band_moments(x: np.ndarray, dt: float, omega_max: float) -> Moments:
    """The moments of the part of a record `x` (sampled every `dt` s) at angular frequencies up to
    `omega_max` (rad/s): its mean, m0 = sum of the periodogram's one-sided powers |X_k|^2 2/N^2 of
    0 < omega_k <= omega_max and m2 = the same sum weighted by omega_k^2 (Parseval: over all
    frequencies m0 is the record's variance). Why: a record whose band of interest (the waves') is
    buried under other content (sensor noise, the plant's step) is judged on that band alone.

    Parameters
    ----------
    x : ndarray
        The record, sampled uniformly.
    dt : float
        The sample interval, s.
    omega_max : float
        The band's upper edge, rad/s.
    """
    x = np.asarray(x, float)
    mean = float(np.mean(x))
    n = len(x)
    power = np.abs(np.fft.rfft(x - mean)) ** 2 * (2.0 / n ** 2)
    if n % 2 == 0:
        power[-1] /= 2.0   # the Nyquist bin has no mirror image
    omega = 2.0 * math.pi * np.fft.rfftfreq(n, dt)
    band = (omega > 0) & (omega <= omega_max)
    return Moments(mean, float(np.sum(power[band])), float(np.sum(omega[band] ** 2 * power[band])))


def rms(m: Moments) -> float:
    """sqrt(mean^2 + m0), the root mean square about zero (x's unit).

    Parameters
    ----------
    m : Moments
        The record's moments.
    """
    return math.sqrt(m.mean ** 2 + m.m0)


def significant_amplitude(m: Moments) -> float:
    """2 sigma, the significant single amplitude (x's unit).

    Parameters
    ----------
    m : Moments
        The record's moments.
    """
    return 2.0 * m.sigma


def upcrossings(m: Moments, exposure: float) -> float:
    """N = exposure / T_z, the expected number of zero upcrossings (cycles) in `exposure` s.

    Parameters
    ----------
    m : Moments
        The record's moments.
    exposure : float
        The exposure, s.
    """
    return exposure / m.zero_upcrossing_period


def mpm(m: Moments, exposure: float) -> float:
    """The most probable largest excursion |x - mean| in `exposure` s: sigma sqrt(2 ln N)
    (Rayleigh-distributed amplitudes, N cycles; N <= 1 gives 0: no full cycle).

    Parameters
    ----------
    m : Moments
        The record's moments.
    exposure : float
        The exposure, s.
    """
    n = upcrossings(m, exposure)
    return m.sigma * math.sqrt(2.0 * math.log(n)) if n > 1 else 0.0


def upcrossing_rate(m: Moments, level: float) -> float:
    """Expected upcrossings per s of |x| beyond `level` on either side (Rice): nu0 (exp(-(a -
    mean)^2 / 2 m0) + exp(-(a + mean)^2 / 2 m0)), nu0 = 1 / T_z.

    Parameters
    ----------
    m : Moments
        The record's moments.
    level : float
        The level a, x's unit (>= 0).

    Returns
    -------
    float
        The rate, 1/s.
    """
    if m.m0 <= 0:
        return 0.0 if abs(m.mean) <= level else math.inf
    nu0 = 1.0 / m.zero_upcrossing_period
    return nu0 * (math.exp(-(level - m.mean) ** 2 / (2 * m.m0)) + math.exp(-(level + m.mean) ** 2 / (2 * m.m0)))


def exceedance_probability(rates: list[float], exposure: float) -> float:
    """P(at least one exceedance in `exposure` s) for independent Poisson upcrossings at the
    summed rates: 1 - exp(-T sum nu).

    Parameters
    ----------
    rates : list of float
        The upcrossing rates nu of the levels, 1/s.
    exposure : float
        The exposure T, s.
    """
    total = sum(rates)
    return 1.0 if math.isinf(total) else -math.expm1(-total * exposure)


def halves_disagree(first: Moments, second: Moments, tolerance: float) -> bool:
    """The two halves of a record give sigmas that differ by more than `tolerance` (a share)
    of their mean.

    Parameters
    ----------
    first, second : Moments
        The moments of the record's two halves.
    tolerance : float
        The largest difference of their sigmas as a share of their mean, 1.
    """
    a, b = first.sigma, second.sigma
    mean = 0.5 * (a + b)
    return mean > 0 and abs(a - b) > tolerance * mean
