"""Post-run table of the Kang & Tsao (2016) examples: excitation of the 2.4 kHz bending mode.

``[analysis] tables = ["bending_band_rms"]``: per analysis window, per recorded ``y`` (true
displacement) and ``ym`` (measured), per channel, the RMS [signal unit] in the band
2.2-2.6 kHz around the first bending mode (Table 1), from Welch's PSD integrated over the band
(:func:`amblab.analysis.spectrum.psd`, 100 ms segments). This is the number behind Fig. 15:
the plug-in without the notch lifts the band on the translational axes, the notch restores it.
"""

from __future__ import annotations

import numpy as np

from ...analysis.series import rows, searchsorted
from ...analysis.spectrum import psd
from ...analysis.tables import TABLES

__all__ = ["bending_band_rms", "BAND_HZ"]

#: band [Hz] around the 2.4 kHz first bending mode
BAND_HZ = (2200.0, 2600.0)


def bending_band_rms(results) -> dict:
    """Band RMS 2.2-2.6 kHz per window, signal (``y``, ``ym``) and channel."""
    dt = float(results.time_s[1] - results.time_s[0])
    out: dict = {"band_hz": list(BAND_HZ)}
    for w in results.windows:  # each window read alone (a lazy Results: from its file)
        i0, i1 = searchsorted(results.time_s, w.start_s), searchsorted(results.time_s, w.end_s)
        entry = {}
        for sig in ("y", "ym"):
            if sig not in results.signals or i1 - i0 < 16:
                continue
            x = rows(results.signals[sig], i0, i1)
            f, p = psd(x, dt, nperseg=min(len(x), int(round(0.1 / dt))))
            band = (f >= BAND_HZ[0]) & (f <= BAND_HZ[1])
            rms = np.sqrt(np.sum(p[band], axis=0) * f[1])
            entry[sig] = {ch: float(v) for ch, v in zip(results.channels[sig], rms,
                                                        strict=True)}
        out[w.name] = entry
    return out


TABLES["bending_band_rms"] = bending_band_rms
