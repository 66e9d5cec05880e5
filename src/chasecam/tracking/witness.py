"""The phone as the identity witness: which track carries the subject's phone.

Each fix is tested against every live confirmed track, not only the subject's. For each
track i the witness keeps a :class:`~chasecam.tracking.phone.PhoneErrorFilter` (the
phone's slow error and latency, as they would be if the phone were on that track) and
accumulates the log-likelihood ratio of the fixes under "the phone is on track i" against
"the phone is on none of them"::

    E_i ← E_i · e^(−Δt / memory_s) + ln N(r_i; 0, S_i) − ln p_bg

r_i, S_i the filter's innovation and its covariance (the track's own uncertainty, the
phone's white noise, the slow error's and the latency's current uncertainty), p_bg the
density of a fix from elsewhere: the phone's own spread at the χ²₂(0.99) contour. A fix
outside a track's gate (``gate_prob``) counts as on the gate's contour for it (robust:
one bad fix costs a bounded amount) and does not update its filter. A fix outside every
track's gate that also jumped further from the last good fix than ``speed_max_m_s``
allows (plus 3σ) is a glitch: refused, no evidence changes.

A fix that reports the phone's velocity (GLOBAL_POSITION_INT's, or FOLLOW_TARGET's with
its VEL bit: the receiver's Doppler velocity, good to a few tenths of a m/s) adds the
same kind of term for it, against the track's velocity::

    + ln N(v_fix − v_i; 0, P_v,i + σ_v² I) − ln p_bg,v

with p_bg,v the density at the χ²₂(0.99) contour of σ_v² I (``vel_sigma_m_s``; robust in
the same way). Positions 3–5 m apart tell two riders on one road apart only over many
fixes; their velocities, as soon as one brakes, turns or overtakes.

Because the slow error is modelled (the phone's fixes are not independent), a look-alike
10 m away is not "half a metre better" on each of a hundred fixes: the evidence grows
as fast as the fixes actually tell the tracks apart — the first fixes by the offset the
slow error's prior does not allow, later ones by differences of motion.

Decision, with hysteresis (E of a track with fewer than ``min_fixes`` tests is not
eligible; "others" includes 0, the "on none of them" hypothesis):

- with no subject, or one that was a guess (chosen_by "auto" or a "policy:…"), the best
  track becomes the subject once E_best − max(E_others, 0) ≥ ``choose_margin``;
- a subject chosen by the operator or by the phone is overruled only when, in addition,
  E_best − E_subject ≥ ``switch_margin``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from chasecam.tracking.phone import _LOG_2PI, PhoneConfig, PhoneErrorFilter
from chasecam.uncertainty.distance import chi2_quantile

FloatArray = NDArray[np.float64]
BACKGROUND_PROB = 0.99
FIRM_CHOOSERS = ("operator", "phone")


@dataclass
class _Hypothesis:
    filt: PhoneErrorFilter
    evidence: float = 0.0
    tests: int = 0
    last_s: float = -math.inf


@dataclass
class WitnessVerdict:
    """What one fix said.

    ``accepted``: the fix fits some track or the phone's own path (False: a glitch,
    ``reason`` says why). ``switch_to``: the track to make the subject now (None: keep),
    ``text`` the line to say. ``supported``: the track the evidence favours (if any), with
    ``lead`` its log-likelihood lead. ``evidence``: E per tested track id.
    """

    accepted: bool
    reason: str = ""
    switch_to: int | None = None
    text: str = ""
    supported: int | None = None
    lead: float = 0.0
    evidence: dict[int, float] = field(default_factory=dict)


class PhoneWitness:
    """Accumulates each track's likelihood of carrying the phone; proposes the subject.

    Parameters
    ----------
    cfg : PhoneConfig
    speed_max_m_s : float
        With no track fitting a fix, the largest plausible speed of the phone between
        two fixes, m/s (the glitch test).
    """

    def __init__(self, cfg: PhoneConfig, speed_max_m_s: float) -> None:
        self.cfg = cfg
        self.speed_max_m_s = speed_max_m_s
        self.gate_d2 = float(chi2_quantile(cfg.gate_prob, 2))
        self.bg_d2 = float(chi2_quantile(BACKGROUND_PROB, 2))
        self.hyp: dict[int, _Hypothesis] = {}
        self._last: tuple[float, FloatArray, float] | None = None  # (t, fix n e, h_acc)
        self.fixes = 0
        self.glitches = 0

    def on_fix(
        self,
        t_s: float,
        z_ne_m: FloatArray,
        h_acc_m: float,
        tracks: tuple[FloatArray, FloatArray, FloatArray, NDArray[np.bool_], float],
        subject_id: int | None,
        chosen_by: str,
        extra_age_s: float = 0.0,
        vel_ne_m_s: FloatArray | None = None,
    ) -> WitnessVerdict:
        """Test a fix (arrived at ``t_s``, (n, e) m, reported accuracy m) against the tracks.

        ``tracks`` = (ids (N,), x (N, ≥4) NED position and velocity, P (N, ≥4, ≥4),
        confirmed (N,), the estimates' time s); ``vel_ne_m_s`` the phone's reported
        velocity (n, e) m/s, if it reports one. Returns the verdict; the caller makes the
        switch (``SubjectKeeper.switch_to``) and says it.
        """
        ids, x, P, confirmed, t_tracks = tracks
        z = np.asarray(z_ne_m, float)[:2]
        self.fixes += 1
        live = {int(i) for i, c in zip(ids.tolist(), confirmed.tolist(), strict=True) if c}
        for gone in set(self.hyp) - live:
            del self.hyp[gone]
        s_ref = h_acc_m**2 + self.cfg.bias_sigma_m**2  # the fix's spread about the phone
        ll_bg = -0.5 * self.bg_d2 - _LOG_2PI - math.log(s_ref)
        vz = None
        if vel_ne_m_s is not None:
            vz = np.asarray(vel_ne_m_s, float)[:2]
            if not np.all(np.isfinite(vz)):
                vz = None
        sv2 = self.cfg.vel_sigma_m_s**2
        ll_bg_v = -0.5 * self.bg_d2 - _LOG_2PI - math.log(sv2)
        terms: dict[int, tuple[float, bool]] = {}
        tests = []
        dt = max(0.0, t_s - t_tracks)
        for row in np.flatnonzero(confirmed):
            tid = int(ids[row])
            h = self.hyp.get(tid)
            if h is None:
                h = self.hyp[tid] = _Hypothesis(PhoneErrorFilter(self.cfg, h_acc_m, t_s))
            v = x[row, 3:5]
            p = x[row, :2] + dt * v
            Pr = P[row]
            Pp = Pr[:2, :2] + dt * (Pr[:2, 3:5] + Pr[3:5, :2]) + dt * dt * Pr[3:5, 3:5]
            h.filt.predict(t_s, h_acc_m)
            r, S, H = h.filt.innovation(z, p, v, Pp, h_acc_m, extra_age_s)
            d2 = PhoneErrorFilter.nis(r, S)
            inside = d2 <= self.gate_d2
            term = self._robust_ll(d2, S) - ll_bg
            if vz is not None:  # the phone's velocity against the track's
                Sv = Pr[3:5, 3:5] + sv2 * np.eye(2)
                rv = vz - v
                d2v = float(rv @ np.linalg.solve(Sv, rv))
                term += self._robust_ll(d2v, Sv) - ll_bg_v
            terms[tid] = (term, inside)
            tests.append((h, r, S, H, inside))
        fits_any = any(inside for _, inside in terms.values())
        if not fits_any and (why := self._jumped(t_s, z, h_acc_m)):
            self.glitches += 1
            return WitnessVerdict(False, why, evidence=self.evidence())
        self._last = (t_s, z.copy(), h_acc_m)
        for (h, r, S, H, inside), (term, _) in zip(tests, terms.values(), strict=True):
            h.evidence = h.evidence * math.exp(-(t_s - h.last_s) / self.cfg.memory_s) + term
            h.last_s = t_s
            h.tests += 1
            if inside:
                h.filt.update(r, S, H)
        return self._decide(subject_id, chosen_by)

    def _robust_ll(self, d2: float, S: FloatArray) -> float:
        """ln N of an innovation with Mahalanobis d² and covariance S (2 × 2), its d² held
        at the gate's contour (one bad fix costs a bounded amount)."""
        return -0.5 * (min(d2, self.gate_d2) + math.log(np.linalg.det(S))) - _LOG_2PI

    def evidence(self) -> dict[int, float]:
        """E per track id (log-likelihood ratio against 'none of them')."""
        return {tid: h.evidence for tid, h in self.hyp.items()}

    def filter_of(self, track_id: int) -> PhoneErrorFilter | None:
        """The phone's error filter as it is on track ``track_id`` (None if never tested)."""
        h = self.hyp.get(track_id)
        return h.filt if h is not None else None

    def _jumped(self, t_s: float, z: FloatArray, h_acc_m: float) -> str:
        last = self._last
        if last is None:
            return ""
        dt = max(0.0, t_s - last[0])
        d = float(np.hypot(*(z - last[1])))
        sig = math.sqrt(h_acc_m**2 + last[2] ** 2)
        if d > self.speed_max_m_s * dt + 3.0 * sig:
            return f"beacon fix fits no track and jumped {d:.0f} m in {dt:.1f} s"
        return ""

    def _decide(self, subject_id: int | None, chosen_by: str) -> WitnessVerdict:
        ev = self.evidence()
        eligible = {t: e for t, e in ev.items() if self.hyp[t].tests >= self.cfg.min_fixes}
        out = WitnessVerdict(True, evidence=ev)
        if not eligible:
            return out
        best = max(eligible, key=lambda t: (eligible[t], -t))
        others = [e for t, e in ev.items() if t != best]
        lead = eligible[best] - max([0.0, *others])
        out.lead = lead
        if lead < self.cfg.choose_margin:
            return out
        out.supported = best
        if best == subject_id:
            return out
        firm = subject_id is not None and chosen_by in FIRM_CHOOSERS
        if firm and eligible[best] - ev.get(subject_id, 0.0) < self.cfg.switch_margin:  # type: ignore[arg-type]
            return out
        was = f"was {subject_id}" if subject_id is not None else "none before"
        out.switch_to = best
        out.text = f"phone says the subject is track {best} ({was})"
        return out
