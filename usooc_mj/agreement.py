"""Does a replay agree with the prediction? The self-check of every solved α (issue 36).

A sweep predicts the outcome's mean and sd at T (the moments its problem propagates) and replays
the plan by Monte Carlo. `check` sets the two side by side in units that do not depend on the
number of trials, each with its 95 % sampling interval:

    sd ratio        s / σ̂           sampled sd over predicted sd (1 where they agree)
    mean offset     (x̄ − m̂) / σ̂      sampled minus predicted mean, in predicted sd (0 where they agree)

The intervals are the estimate ± Z95 standard errors (`standard_errors`): SE(x̄) = s/√n, and
SE(s) = SE(s²)/(2s) with SE(s²) = √((μ4 − μ2²(n − 3)/(n − 1))/n) from the fourth central moment,
so an outcome that is not Gaussian (under a Bernoulli ξ it is a mixture) gets the right width.
`usooc validate` takes its standard errors from the same function.

The rule. A z-score alone is no criterion: with enough trials any difference is beyond sampling
(the wrist at 100 000 trials: z = 21.6 for a mean offset of 0.07 sd). So an α **agrees** when the
95 % interval of its sd ratio reaches into [0.9, 1.1] and that of its mean offset into
[−0.5, 0.5] (the project's bars: sd within 10 %, mean within half a predicted sd); it
**disagrees** (marked in the CLI's table and in `usooc report`, a warning, not a failure) when
either interval lies wholly outside its band, i.e. the replay shows, beyond sampling, a difference
larger than the tolerance. `beyond_sampling` says, for information, whether either interval
excludes the exact value (1, 0): a difference that is real but may be too small to matter.

Where the prediction has no spread (σ̂ = 0: a noise-free problem at α = 0) there is no scale:
no ratio and no offset in sd; the mean offset is given in the outcome's own units (`mean_offset`,
as always) and the α is not judged (`agrees` None).
"""

from typing import Optional

import numpy as np

Z95 = 1.959963984540054        # the standard normal's 97.5 % quantile: two-sided 95 % intervals
SD_RATIO_BAND = (0.9, 1.1)     # the sd agrees within 10 %
MEAN_OFFSET_BAND = (-0.5, 0.5)  # the mean agrees within half a predicted sd


def standard_errors(n, mu2, mu4):
    """(sd, SE of the mean, SE of the sd) of n samples with central moments μ2, μ4 (arrays or
    numbers, about the sample mean, divided by n): sd = √(μ2 n/(n − 1)), SE(mean) = sd/√n and
    SE(sd) = SE(s²)/(2 sd), SE(s²) = √(max(μ4 − μ2²(n − 3)/(n − 1), 0)/n); SE(sd) = 0 where sd = 0."""
    mu2, mu4 = np.asarray(mu2, float), np.asarray(mu4, float)
    s2 = mu2 * n / (n - 1)
    sd = np.sqrt(s2)
    se_mean = np.sqrt(s2 / n)
    se_s2 = np.sqrt(np.maximum(mu4 - mu2 ** 2 * (n - 3) / (n - 1), 0.0) / n)
    se_sd = np.where(sd > 0, se_s2 / (2 * np.where(sd > 0, sd, 1.0)), 0.0)
    return sd, se_mean, se_sd


def _interval(value, se):
    return [float(value - Z95 * se), float(value + Z95 * se)]


def _reaches(interval, band) -> bool:
    """Whether the closed interval overlaps the band."""
    return interval[0] <= band[1] and interval[1] >= band[0]


def check(samples, predicted_mean: float, predicted_sd: float) -> dict:
    """The replay's outcome at T (`samples`, one per trial, n ≥ 2) against the predicted mean and
    sd, as a JSON-ready dict (see the module's docstring for the rule):

        n, sampled_mean, sampled_sd, mean_offset, mean_offset_interval   (outcome's units)
        sd_ratio, sd_ratio_interval, mean_offset_sd, mean_offset_sd_interval   (None where σ̂ = 0)
        beyond_sampling   either interval excludes its exact value (1, 0); None where σ̂ = 0
        agrees            both intervals reach into their bands; None where σ̂ = 0 (not judged)
        level, sd_ratio_band, mean_offset_sd_band   the rule's constants

    ValueError for fewer than two samples or a non-finite one."""
    x = np.asarray(samples, float).ravel()
    if x.size < 2:
        raise ValueError(f"the self-check needs at least 2 trials, got {x.size}")
    if not np.all(np.isfinite(x)):
        raise ValueError("the self-check got a non-finite outcome")
    n = x.size
    mean = float(x.mean())
    d = x - mean
    sd, se_mean, se_sd = (float(v) for v in standard_errors(n, np.mean(d ** 2), np.mean(d ** 4)))
    pm, psd = float(predicted_mean), float(predicted_sd)
    out = {"n": int(n), "sampled_mean": mean, "sampled_sd": sd, "mean_offset": mean - pm,
           "mean_offset_interval": _interval(mean - pm, se_mean), "level": 0.95,
           "sd_ratio_band": list(SD_RATIO_BAND), "mean_offset_sd_band": list(MEAN_OFFSET_BAND)}
    if not (np.isfinite(psd) and psd > 1e-12 * max(1.0, abs(pm))):
        return out | {"sd_ratio": None, "sd_ratio_interval": None, "mean_offset_sd": None,
                      "mean_offset_sd_interval": None, "beyond_sampling": None, "agrees": None}
    ratio, offset = sd / psd, (mean - pm) / psd
    ratio_interval, offset_interval = _interval(ratio, se_sd / psd), _interval(offset, se_mean / psd)
    beyond = not (_reaches(ratio_interval, (1.0, 1.0)) and _reaches(offset_interval, (0.0, 0.0)))
    agrees = _reaches(ratio_interval, SD_RATIO_BAND) and _reaches(offset_interval, MEAN_OFFSET_BAND)
    return out | {"sd_ratio": ratio, "sd_ratio_interval": ratio_interval, "mean_offset_sd": offset,
                  "mean_offset_sd_interval": offset_interval, "beyond_sampling": beyond, "agrees": agrees}


def disagrees(agreement: Optional[dict]) -> bool:
    """Whether a record's `agreement` marks its α (False where there is none or it was not judged)."""
    return bool(agreement) and agreement.get("agrees") is False


def short(agreement: Optional[dict]) -> tuple:
    """(sd ratio, offset in sd) as short text, each 'value±half-width' of its 95 % interval
    ('1.02±0.04', '+0.07±0.01'); '—' where there is none."""
    if not agreement or agreement.get("sd_ratio") is None:
        return "—", "—"
    r, (rlo, rhi) = agreement["sd_ratio"], agreement["sd_ratio_interval"]
    o, (olo, ohi) = agreement["mean_offset_sd"], agreement["mean_offset_sd_interval"]
    return f"{r:.2f}±{(rhi - rlo) / 2:.2f}", f"{o:+.2f}±{(ohi - olo) / 2:.2f}"


RULE = (f"an α agrees when the 95 % interval of its sd ratio reaches into "
        f"[{SD_RATIO_BAND[0]:g}, {SD_RATIO_BAND[1]:g}] and that of its mean offset into "
        f"[{MEAN_OFFSET_BAND[0]:g}, {MEAN_OFFSET_BAND[1]:g}] predicted sd")  # the rule in words, for the table and page
