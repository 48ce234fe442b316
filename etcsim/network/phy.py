r"""The physical layer (spec 07 §3): framing, padding and airtime, range, decoding, profiles.

A message of ``B`` bits takes :math:`n_f = \lceil B / F \rceil` frames (one if ``F`` is null,
and at least one); frame ``i`` carries :math:`p_i = F` payload bits for :math:`i < n_f` and
:math:`p_{n_f} = B - (n_f - 1) F`, and is padded to the minimum frame size ``m``:

.. math::

    W(B) = \sum_{i=1}^{n_f} \max(p_i + o,\ m), \qquad T_{air}(B) = T_{pre} + W(B) / R.

A message with :math:`n_f > F_n` cannot be sent (one message is one packet): `frames_problem`
words the refusal. The two reference profiles of spec 07 §3.3 are in `PROFILES`.
"""

from __future__ import annotations

from types import MappingProxyType

from etcsim.config import config, param
from etcsim.network.acoustic import AcousticSpec

__all__ = [
    "PROFILES",
    "FrameSpec",
    "PhySpec",
    "airtime",
    "check_phy",
    "frame_count",
    "frame_payloads",
    "frames_problem",
    "on_air_bits",
]


@config
class FrameSpec:
    """Frames of a packet (spec 07 §3.1): payload per frame, overhead, padding, most frames."""

    max_payload_bits: int | None = param(
        None, doc="payload bits per frame F (none: one frame of any size)", ge=1
    )
    overhead_bits: int = param(0, doc="overhead bits per frame o", ge=0)
    min_bits: int = param(0, doc="minimum frame size m, in bits (shorter frames padded)", ge=0)
    max_frames: int | None = param(None, doc="most frames per packet (none: unlimited)", ge=1)


@config
class PhySpec:
    """The modem (spec 07 §3): bit rate, preamble, frames, range, decoding, acoustics, capture.

    ``bit_rate`` is required with a MAC (`check_phy`); the others have defaults. ``range_max``
    is None for an unlimited range (the scenario loader refuses non-finite numbers, so
    "infinite" is spelt ``null``).
    """

    bit_rate: float | None = param(None, doc="bit rate R, in bit/s (required with a MAC)", gt=0.0)
    preamble: float = param(0.0, doc="preamble (acquisition) time per packet, in s", ge=0.0)
    frame: FrameSpec = param(default_factory=FrameSpec, doc="framing and padding")
    range_max: float | None = param(
        None,
        doc="largest sender-receiver distance that hears a transmission, in m (none: "
        "unlimited, every node hears every transmission)",
        gt=0.0,
    )
    decode_time: float = param(0.0, doc="time from a reception's end to its delivery, in s", ge=0.0)
    acoustic: AcousticSpec | None = param(
        None, doc="acoustic link budget for received levels and the acoustic loss model"
    )
    capture: float | None = param(
        None,
        doc="capture threshold c, in dB: an overlapped reception with SIR >= c survives "
        "(none: every overlap is a collision)",
        gt=0.0,
    )

    def check(self) -> list[tuple[str, str]]:
        """Cross-field checks: ``capture`` needs ``acoustic`` (received levels)."""
        if self.capture is not None and self.acoustic is None:
            return [("capture", "expected channel.phy.acoustic for capture, found none")]
        return []


def check_phy(phy: PhySpec | None, mac: str) -> list[tuple[str, str]]:
    """Problems of ``channel.phy`` under the MAC model `mac` (spec 07 §13), keys under ``channel``.

    A MAC other than ``none`` needs ``phy.bit_rate``.

    Parameters
    ----------
    phy : PhySpec or None
        ``channel.phy``; None when the scenario has none.
    mac : str
        ``channel.mac.model``.

    Returns
    -------
    list of tuple of (str, str)
        ``("phy.bit_rate", message)``, or an empty list.
    """
    if mac != "none" and (phy is None or phy.bit_rate is None):
        return [
            ("phy.bit_rate", f"expected channel.phy.bit_rate with channel.mac {mac}, found none")
        ]
    return []


def _check_bits(bits: int) -> None:
    if isinstance(bits, bool) or not isinstance(bits, int) or bits < 0:
        raise ValueError(f"`bits` must be an integer >= 0, found {bits!r}")


def frame_count(bits: int, frame: FrameSpec) -> int:
    r"""Frames of a message (spec 07 §3.1): :math:`n_f = \max(1, \lceil B / F \rceil)`.

    Parameters
    ----------
    bits : int
        Message size ``B`` before framing (>= 0).
    frame : FrameSpec
        The framing.
    """
    _check_bits(bits)
    if frame.max_payload_bits is None:
        return 1
    return max(1, -(-bits // frame.max_payload_bits))


def frame_payloads(bits: int, frame: FrameSpec) -> tuple[int, ...]:
    """Payload bits of each frame (spec 07 §3.1): ``F`` each, the remainder in the last.

    Parameters
    ----------
    bits : int
        Message size ``B`` before framing (>= 0).
    frame : FrameSpec
        The framing.
    """
    n = frame_count(bits, frame)
    if n == 1:
        return (bits,)
    full = frame.max_payload_bits
    return (full,) * (n - 1) + (bits - (n - 1) * full,)


def on_air_bits(bits: int, frame: FrameSpec) -> int:
    r"""On-air bits :math:`W(B) = \sum_i \max(p_i + o, m)` (spec 07 §3.1), preamble excluded.

    Parameters
    ----------
    bits : int
        Message size ``B`` before framing (>= 0).
    frame : FrameSpec
        The framing.
    """
    n = frame_count(bits, frame)
    o, m = frame.overhead_bits, frame.min_bits
    last = bits - (n - 1) * frame.max_payload_bits if n > 1 else bits
    full = (n - 1) * max(frame.max_payload_bits + o, m) if n > 1 else 0
    return full + max(last + o, m)


def airtime(bits: int, phy: PhySpec) -> float:
    r"""Airtime :math:`T_{air}(B) = T_{pre} + W(B) / R` in s (spec 07 §3.1).

    The frame limit ``max_frames`` is not applied here: `frames_problem` says whether the
    message can be sent at all.

    Parameters
    ----------
    bits : int
        Message size ``B`` before framing (>= 0).
    phy : PhySpec
        The modem; its ``bit_rate`` must be set.
    """
    if phy.bit_rate is None:
        raise ValueError("`phy.bit_rate` must be set to compute an airtime, found none")
    return phy.preamble + on_air_bits(bits, phy.frame) / phy.bit_rate


def frames_problem(kind: str, bits: int, frame: FrameSpec) -> str | None:
    """Why a message cannot be one packet (spec 07 §3.1, §13), or None when it can.

    Parameters
    ----------
    kind : str
        The message kind, for the message.
    bits : int
        Its size ``B`` before framing.
    frame : FrameSpec
        The framing.

    Returns
    -------
    str or None
        E.g. ``expected 'dekf' (512 bits) in at most 1 frame of 256 bits, found 2 frames``.
    """
    n = frame_count(bits, frame)
    limit = frame.max_frames
    if limit is None or n <= limit:
        return None
    frames = "frame" if limit == 1 else "frames"
    return (
        f"expected {kind!r} ({bits} bits) in at most {limit} {frames} of "
        f"{frame.max_payload_bits} bits, found {n} frames"
    )


PROFILES = MappingProxyType(
    {
        # WHOI Micro-Modem packet type 0 (FH-FSK): one 32-byte frame.
        "fsk80": PhySpec(
            bit_rate=80.0,
            preamble=0.3,
            frame=FrameSpec(max_payload_bits=256, min_bits=256, max_frames=1),
        ),
        # A PSK packet of three 64-byte frames: 1536 bits in 2.95 s, plus 0.3 s of signal.
        "psk520": PhySpec(
            bit_rate=520.0,
            preamble=0.3,
            frame=FrameSpec(max_payload_bits=512, min_bits=512, max_frames=3),
        ),
    }
)
"""The reference profiles of spec 07 §3.3 by name: ``fsk80`` and ``psk520`` (read-only)."""
