r"""The underwater acoustic link budget (spec 07 §7.2): Thorp, spreading, Wenz noise, BER, PER.

Frequencies are in kHz inside the Thorp and noise formulas and in Hz for bandwidths; distances
in m; levels in dB (re 1 µPa at 1 m for source levels, re 1 µPa²/Hz for noise spectra).

.. math::

    \mathrm{SNR} = SL - TL(d) - NL, \qquad
    E_b/N_0 = \mathrm{SNR} + 10\log_{10}(B_w / R), \qquad
    \mathrm{PER} = 1 - (1 - \mathrm{BER})^W

with ``W`` the on-air bits of spec 07 §3.1 (overhead and padding included, preamble not).
Sources: Stojanovic 2007, Thorp 1967, Coates 1990 (noise), Proakis (BER).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Annotated, Literal

from etcsim.config import Tag, config, param

__all__ = [
    "AcousticLoss",
    "AcousticSpec",
    "ConstantNoise",
    "NoiseSpec",
    "WenzNoise",
    "ber",
    "ebn0_from_snr",
    "noise_level",
    "noise_psd",
    "per",
    "received_level",
    "reception_per",
    "sir_db",
    "snr_db",
    "thorp",
    "transmission_loss",
]

MODULATIONS = ("bpsk", "bfsk")
"""The modulations whose bit error rate `ber` knows."""


@config
class WenzNoise:
    """Ambient noise as the sum of turbulence, shipping, wind and thermal spectra (Wenz)."""

    model: Literal["wenz"] = param(
        "wenz", doc="noise model: turbulence + shipping + wind + thermal"
    )
    shipping: float = param(0.5, doc="shipping activity, 0 (none) to 1 (heavy)", ge=0.0, le=1.0)
    wind: float = param(5.0, doc="wind speed, in m/s", ge=0.0)


@config
class ConstantNoise:
    """Ambient noise of one power spectral density over the band."""

    model: Literal["constant"] = param("constant", doc="noise model: a constant spectrum")
    psd: float = param(doc="noise power spectral density, in dB re 1 µPa²/Hz")


NoiseSpec = Annotated[WenzNoise | ConstantNoise, Tag("model")]
"""``channel.phy.acoustic.noise``: `WenzNoise` (the default) or `ConstantNoise`."""


@config
class AcousticSpec:
    """The acoustic link of ``channel.phy.acoustic`` (spec 07 §7.2): carrier, band, source."""

    frequency: float = param(doc="carrier frequency, in kHz", gt=0.0, le=1000.0)
    bandwidth: float = param(doc="signal bandwidth, in Hz", gt=0.0)
    source_level: float = param(doc="source level, in dB re 1 µPa at 1 m")
    spreading: float = param(
        1.5, doc="spreading factor k: 1 cylindrical, 2 spherical", ge=1.0, le=2.0
    )
    noise: NoiseSpec = param(default_factory=WenzNoise, doc="ambient noise model")


@config
class AcousticLoss:
    """Loss model ``acoustic`` (spec 07 §7.2): each reception lost with probability PER(d).

    One uniform draw ``u`` per reception from the link's stream at the on-air start; lost iff
    ``u < PER``. Needs a MAC and ``channel.phy.acoustic`` (checked where both are known).
    """

    model: Literal["acoustic"] = param("acoustic", doc="loss model: SNR-dependent (acoustic)")
    modulation: Literal["bpsk", "bfsk"] = param(
        doc="modulation of the bit error rate: coherent bpsk or non-coherent bfsk"
    )


def thorp(f_khz: float) -> float:
    r"""Thorp absorption (spec 07 §7.2) in dB/km.

    .. math::

        \alpha(f) = \frac{0.11 f^2}{1 + f^2} + \frac{44 f^2}{4100 + f^2}
        + 2.75\cdot10^{-4} f^2 + 0.003

    Parameters
    ----------
    f_khz : float
        Frequency, in kHz.
    """
    f2 = f_khz * f_khz
    return 0.11 * f2 / (1.0 + f2) + 44.0 * f2 / (4100.0 + f2) + 2.75e-4 * f2 + 0.003


def transmission_loss(d_m: float, f_khz: float, k: float) -> float:
    r"""Transmission loss (spec 07 §7.2), in dB: :math:`TL = 10 k \log_{10} d + \alpha(f) d / 1000`.

    The reference distance is 1 m; a shorter distance (two nodes at one point) counts as 1 m,
    so that the loss stays finite.

    Parameters
    ----------
    d_m : float
        Distance, in m (>= 0).
    f_khz : float
        Frequency, in kHz.
    k : float
        Spreading factor: 1 cylindrical, 2 spherical, 1.5 "practical".
    """
    if not d_m >= 0.0:
        raise ValueError(f"`d_m` must be >= 0, found {d_m!r}")
    d = max(d_m, 1.0)
    return k * 10.0 * math.log10(d) + thorp(f_khz) * d / 1000.0


def noise_psd(f_khz: float, shipping: float, wind: float) -> float:
    r"""Wenz ambient noise spectrum (spec 07 §7.2), in dB re 1 µPa²/Hz.

    .. math::

        N_t &= 17 - 30\log f, \quad
        N_s = 40 + 20(s - 0.5) + 26\log f - 60\log(f + 0.03), \\
        N_w &= 50 + 7.5\sqrt w + 20\log f - 40\log(f + 0.4), \quad
        N_{th} = -15 + 20\log f, \\
        N(f) &= 10\log_{10}\textstyle\sum_x 10^{N_x/10}

    Parameters
    ----------
    f_khz : float
        Frequency, in kHz (> 0).
    shipping : float
        Shipping activity ``s`` in [0, 1].
    wind : float
        Wind speed ``w``, in m/s (>= 0).
    """
    if not f_khz > 0.0:
        raise ValueError(f"`f_khz` must be > 0, found {f_khz!r}")
    lf = math.log10(f_khz)
    parts = (
        17.0 - 30.0 * lf,
        40.0 + 20.0 * (shipping - 0.5) + 26.0 * lf - 60.0 * math.log10(f_khz + 0.03),
        50.0 + 7.5 * math.sqrt(wind) + 20.0 * lf - 40.0 * math.log10(f_khz + 0.4),
        -15.0 + 20.0 * lf,
    )
    return 10.0 * math.log10(math.fsum(10.0 ** (n / 10.0) for n in parts))


def noise_level(spec: AcousticSpec) -> float:
    """Noise level over the band (spec 07 §7.2), in dB: ``NL = N(f) + 10 log10(B_w)``.

    Parameters
    ----------
    spec : AcousticSpec
        The link; its noise model gives ``N(f)``, its bandwidth ``B_w`` in Hz.
    """
    noise = spec.noise
    if isinstance(noise, WenzNoise):
        psd = noise_psd(spec.frequency, noise.shipping, noise.wind)
    else:
        psd = noise.psd
    return psd + 10.0 * math.log10(spec.bandwidth)


def received_level(distance_m: float, acoustic: AcousticSpec) -> float:
    """Received level ``RL = SL - TL(d)`` (spec 07 §4 M4), in dB re 1 µPa.

    Parameters
    ----------
    distance_m : float
        Sender-receiver distance, in m.
    acoustic : AcousticSpec
        Source level, frequency and spreading.
    """
    loss = transmission_loss(distance_m, acoustic.frequency, acoustic.spreading)
    return acoustic.source_level - loss


def snr_db(distance_m: float, acoustic: AcousticSpec) -> float:
    """Signal-to-noise ratio over the band (spec 07 §7.2), in dB: ``SL - TL(d) - NL``.

    Parameters
    ----------
    distance_m : float
        Sender-receiver distance, in m.
    acoustic : AcousticSpec
        The link.
    """
    return received_level(distance_m, acoustic) - noise_level(acoustic)


def ebn0_from_snr(snr: float, bandwidth: float, bit_rate: float) -> float:
    """Energy per bit over noise density (spec 07 §7.2), in dB: ``SNR + 10 log10(B_w / R)``.

    Parameters
    ----------
    snr : float
        Signal-to-noise ratio over the band, in dB.
    bandwidth : float
        Bandwidth ``B_w``, in Hz.
    bit_rate : float
        Bit rate ``R``, in bit/s.
    """
    return snr + 10.0 * math.log10(bandwidth / bit_rate)


def ber(ebn0_db: float, modulation: str) -> float:
    r"""Bit error rate (spec 07 §7.2; Proakis) at :math:`E_b/N_0` given in dB.

    ``bpsk`` (coherent): :math:`\tfrac12\operatorname{erfc}\sqrt{E_b/N_0}`; ``bfsk``
    (non-coherent): :math:`\tfrac12 e^{-E_b/(2N_0)}`, :math:`E_b/N_0` linear in both.

    Parameters
    ----------
    ebn0_db : float
        Energy per bit over noise spectral density, in dB.
    modulation : str
        ``bpsk`` or ``bfsk``.
    """
    g = 10.0 ** (ebn0_db / 10.0)
    if modulation == "bpsk":
        return 0.5 * math.erfc(math.sqrt(g))
    if modulation == "bfsk":
        return 0.5 * math.exp(-0.5 * g)
    raise ValueError(f"`modulation` must be one of {', '.join(MODULATIONS)}, found {modulation!r}")


def per(ber: float, bits: int) -> float:
    """Packet error rate (spec 07 §7.2): ``1 - (1 - BER)**W``, as ``-expm1(W log1p(-BER))``.

    Parameters
    ----------
    ber : float
        Bit error rate, in [0, 1].
    bits : int
        On-air bits ``W`` of the packet (>= 0).
    """
    if not 0.0 <= ber <= 1.0:
        raise ValueError(f"`ber` must be in [0, 1], found {ber!r}")
    if bits < 0:
        raise ValueError(f"`bits` must be >= 0, found {bits!r}")
    if bits == 0:
        return 0.0
    if ber == 1.0:  # log1p(-1) is -inf
        return 1.0
    return -math.expm1(bits * math.log1p(-ber))


def reception_per(
    distance_m: float,
    on_air_bits: int,
    bit_rate: float,
    acoustic: AcousticSpec,
    modulation: str,
) -> float:
    """Probability that one reception is lost (spec 07 §7.2): the PER at distance `distance_m`.

    Parameters
    ----------
    distance_m : float
        Sender-receiver distance at the on-air start, in m.
    on_air_bits : int
        On-air bits ``W(B)`` of the packet (spec 07 §3.1).
    bit_rate : float
        Bit rate ``R``, in bit/s.
    acoustic : AcousticSpec
        The link.
    modulation : str
        ``bpsk`` or ``bfsk``.
    """
    eb = ebn0_from_snr(snr_db(distance_m, acoustic), acoustic.bandwidth, bit_rate)
    return per(ber(eb, modulation), on_air_bits)


def sir_db(level: float, others: Iterable[float]) -> float:
    r"""Signal-to-interference ratio (spec 07 §4 M4), in dB.

    :math:`\mathrm{SIR}_r = RL_r - 10\log_{10}\sum_{k\in O_r} 10^{RL_k/10}`; infinite without
    interferers.

    Parameters
    ----------
    level : float
        Received level of the reception, in dB.
    others : iterable of float
        Received levels of the receptions overlapping it at that node, in dB.
    """
    others = list(others)
    if not others:
        return math.inf
    top = max(others)  # factor out the largest term so that the sum cannot overflow
    total = math.fsum(10.0 ** ((rl - top) / 10.0) for rl in others)
    return level - top - 10.0 * math.log10(total)
