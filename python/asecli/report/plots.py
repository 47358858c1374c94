"""Figures (matplotlib, Agg backend): labelled axes with units, written to files."""
from __future__ import annotations

import numpy as np

__all__ = ["plot_sweep", "plot_envelope", "plot_mach_envelope", "plot_keq_scan",
           "plot_lco_curves", "plot_indicial", "plot_root_locus", "plot_command_responses",
           "plot_loop_envelope", "plot_q_study", "plot_loop_mach_lines", "plot_simulation",
           "plot_lco_sweep", "plot_step_runs", "plot_envelope_overlay",
           "plot_mach_line_overlay", "plot_vg", "plot_nyquist_nichols"]

_AXIS = {"q": "dynamic pressure q [Pa]", "speed": "airspeed U [m/s]"}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(plt, fig, path, suptitle=None):
    if suptitle:
        fig.suptitle(suptitle)
    fig.tight_layout()
    # "tight" grows the canvas to hold a legend placed beside the axes (see _legend).
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


def _legend(fig, *axes, fontsize=8):
    """One legend of the labelled artists of ``axes`` (each label once), beside the
    figure's right edge so that it never covers data."""
    handles, labels = [], []
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    if labels:
        fig.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.0, 0.95),
                   fontsize=fontsize)


def plot_sweep(result, path, title=None):
    """Damping ratio and frequency vs the swept quantity, and the root locus."""
    plt = _pyplot()
    fig, (ax_z, ax_f, ax_r) = plt.subplots(1, 3, figsize=(15, 4.6))
    x = result.values
    for m in result.modes:
        line, = ax_z.plot(x, m.damping_ratio, label=m.label)
        ax_f.plot(x, m.frequency_hz, color=line.get_color(), label=m.label)
        ax_r.plot(m.eigenvalues.real, m.eigenvalues.imag / (2 * np.pi), ".", ms=2,
                  color=line.get_color(), label=m.label)
    ax_z.axhline(0.0, color="k", lw=0.8)
    if result.flutter is not None:
        xf = result.flutter.q if result.vary == "q" else result.flutter.speed
        for ax in (ax_z, ax_f):
            ax.axvline(xf, color="r", ls="--", lw=0.8, label=f"flutter {xf:.4g}")
    if result.vary == "q" and x.min() < 0:
        for ax in (ax_z, ax_f):
            ax.axvspan(x.min(), 0.0, color="0.9", label="q < 0 (continuation)")
    ax_z.set(xlabel=_AXIS[result.vary], ylabel="damping ratio ζ [-]",
             ylim=(-0.3, 1.05))
    ax_f.set(xlabel=_AXIS[result.vary], ylabel="frequency [Hz]")
    ax_r.axvline(0.0, color="k", lw=0.8)
    ax_r.set(xlabel="real part [1/s]", ylabel="imaginary part / 2π [Hz]", title="root locus")
    for ax in (ax_z, ax_f, ax_r):
        ax.grid(True, alpha=0.3)
    _legend(fig, ax_z, ax_f)
    _save(plt, fig, path, suptitle=title or f"{result.model}: p-method sweep in {result.vary}")


def plot_envelope(result, path, mach_lines=(0.3,), title=None):
    """Altitude vs flutter airspeed, with sea level and constant-Mach lines."""
    from .. import _core

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 5))
    h = np.array([p["altitude"] for p in result.points])
    U = np.array([p["speed"] for p in result.points])
    ax.plot(U, h / 1000, "o-", label="flutter boundary")
    if len(h):
        hh = np.linspace(h.min(), h.max(), 100)
        for m in mach_lines:
            ax.plot([m * _core.isa(x).speed_of_sound for x in hh], hh / 1000, "--",
                    label=f"M = {m}")
    ax.axhline(0.0, color="k", lw=0.8, label="sea level")
    ax.set(xlabel="airspeed U [m/s]", ylabel="altitude [km]",
           title=title or f"{result.model}: flutter envelope ({result.regime})")
    ax.grid(True, alpha=0.3)
    _legend(fig, ax)
    _save(plt, fig, path)


def plot_mach_envelope(result, path, title=None):
    """Altitude vs airspeed: one fixed-Mach flutter line per Mach (solid), the flight
    line U = M a(h) of the same Mach (dashed) and their intersection, the match point."""
    from .. import _core

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    from ..engine.matchpoint import LINE_SPEED_RANGE

    a0 = _core.isa(0.0).speed_of_sound  # the searched speeds scale with M a(0)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    alts = [p["altitude"] for ln in result.lines for p in ln["points"]]
    hh = np.linspace(min(alts), max(alts), 100) if alts else np.zeros(0)
    for i, ln in enumerate(result.lines):
        c = colours[i % len(colours)]
        h = np.array([p["altitude"] for p in ln["points"]])
        U = np.array([p["speed"] for p in ln["points"]])
        if len(h):
            ax.plot(U, h / 1000, "-", color=c, label=f"flutter, aero at M {ln['mach']:g}")
        # With no flutter line of its own, the flight line has no match point; another
        # Mach's flutter line crossing it is not flutter at this Mach (other aero).
        quiet = (f": no flutter with aero at M {ln['mach']:g} for U <= "
                 f"{LINE_SPEED_RANGE[1] * ln['mach'] * a0:.0f} m/s")
        ax.plot([ln["mach"] * _core.isa(x).speed_of_sound for x in hh], hh / 1000, "--",
                color=c, lw=0.9, label=f"U = {ln['mach']:g} a(h)" + ("" if len(h) else quiet))
        mp = ln["match"]
        if mp["altitude"] is not None:
            ax.plot(mp["speed"], mp["altitude"] / 1000, "*", color=c, ms=13, mec="k",
                    label=f"match point M {ln['mach']:g}: {mp['altitude'] / 1000:.2f} km")
    ax.axhline(0.0, color="k", lw=0.8, label="sea level")
    ax.set(xlabel="airspeed U [m/s]", ylabel="altitude [km]",
           title=title or f"{result.model}: flutter envelope and match points")
    ax.grid(True, alpha=0.3)
    _legend(fig, ax, fontsize=7)
    _save(plt, fig, path)


def plot_indicial(curves, path, title=None):
    """Indicial functions φ(s): ``curves`` maps a legend label to (s, φ) arrays, grouped
    in panels by the label's text before the first colon."""
    plt = _pyplot()
    panels = sorted({k.split(":")[0] for k in curves})
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 4), squeeze=False)
    for ax, panel in zip(axes[0], panels):
        for label, (s, phi) in curves.items():
            if label.split(":")[0] == panel:
                ax.plot(s, phi, label=label.split(":", 1)[1].strip())
        ax.set(xlabel="s = U t / b [semichords]", ylabel=panel, title=panel)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    _save(plt, fig, path, suptitle=title or "indicial functions")


def plot_keq_scan(scan, k_alpha, path, title=None):
    """Brute-force modal plot: damping ratio and frequency vs equivalent stiffness."""
    plt = _pyplot()
    fig, (ax_z, ax_f) = plt.subplots(1, 2, figsize=(11, 4.5))
    x = scan["k_eq"] / k_alpha
    for lab, z, f in zip(scan["labels"], scan["damping_ratio"], scan["frequency_hz"]):
        line, = ax_z.plot(x, z, label=lab)
        ax_f.plot(x, f, color=line.get_color(), label=lab)
    ax_z.axhline(0.0, color="k", lw=0.8)
    ax_z.set(xlabel="k_eq / k_αθ [-]", ylabel="damping ratio ζ [-]", ylim=(-0.3, 1.05))
    ax_f.set(xlabel="k_eq / k_αθ [-]", ylabel="frequency [Hz]")
    for ax in (ax_z, ax_f):
        ax.grid(True, alpha=0.3)
    _legend(fig, ax_z)
    _save(plt, fig, path,
          suptitle=title or "describing function: modes vs equivalent pitch stiffness")


def plot_lco_curves(curves, path, title=None):
    """LCO amplitude (freeplay spring deflection) vs q, one colour per freeplay."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 5))
    for c in curves:
        xs = [q for q, a in zip(c.q, c.amplitude_deg) for _ in a]
        ys = [v for a in c.amplitude_deg for v in a]
        line, = ax.plot(xs, ys, "o", ms=3, label=f"δ = {c.freeplay_deg}° stable")
        xu = [q for q, a in zip(c.q, c.unstable_amplitude_deg) for _ in a]
        yu = [v for a in c.unstable_amplitude_deg for v in a]
        if xu:
            ax.plot(xu, yu, "x", ms=3, color=line.get_color(), label=f"δ = {c.freeplay_deg}° unstable")
    ax.set(xlabel="dynamic pressure q [Pa]", ylabel="LCO amplitude α − θ [deg]",
           title=title or "describing-function LCO amplitude vs q", yscale="log")
    ax.grid(True, alpha=0.3)
    _legend(fig, ax)
    _save(plt, fig, path)


def plot_root_locus(sweep, q_values, path, limits=None, title=None):
    """Closed-loop eigenvalues over q (tracked modes, upper half plane), coloured by q;
    the μ-method limits marked on the damping plot. Modes the engine cannot name
    (controller states, mixed ones) share one legend entry."""
    plt = _pyplot()
    fig, (ax_r, ax_z) = plt.subplots(1, 2, figsize=(12, 4.8))
    q = np.asarray(q_values)
    left, unnamed, dots = 0.0, False, None
    for m in sweep.modes:
        ev = np.asarray(m.eigenvalues)
        if np.all(ev.imag <= 0):
            continue
        label = m.label
        if label == "other":
            label, unnamed = ("other modes" if not unnamed else None), True
        ax_z.plot(q, -ev.real / np.maximum(np.abs(ev), 1e-300), label=label,
                  color="0.6" if m.label == "other" else None, lw=0.8 if m.label == "other" else 1.5)
        dots = ax_r.scatter(ev.real, ev.imag / (2 * np.pi), c=q, s=3, cmap="viridis",
                            vmin=q.min(), vmax=q.max())
        left = min(left, float(ev.real.min()))
    for lim, name in ((getattr(limits, "upper", None), "upper"),
                      (getattr(limits, "lower", None), "lower")):
        if lim is not None:
            ax_z.axvline(lim.q, color="r", ls="--", lw=0.8, label=f"{name} {lim.q:.0f} Pa")
    ax_r.axvline(0.0, color="k", lw=0.8)
    ax_r.set(xlabel="real part [1/s]", ylabel="imaginary part / 2π [Hz]",
             title="root locus, oscillatory modes (colour: q)", xlim=(max(left, -300.0), None))
    if dots is not None:
        fig.colorbar(dots, ax=ax_r, label=_AXIS["q"])
    ax_z.axhline(0.0, color="k", lw=0.8)
    ax_z.set(xlabel=_AXIS["q"], ylabel="damping ratio ζ [-]", ylim=(-0.3, 1.05))
    for ax in (ax_r, ax_z):
        ax.grid(True, alpha=0.3)
    _legend(fig, ax_z)
    _save(plt, fig, path, suptitle=title)


def plot_command_responses(responses, path, title=None):
    """Bode plot of θ_cmd → α at several q, −3 dB bandwidths marked."""
    plt = _pyplot()
    fig, (ax_m, ax_p) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    for r in responses:
        if not r.stable:
            continue
        line, = ax_m.semilogx(r.frequency_hz, 20 * np.log10(r.magnitude),
                              label=f"q = {r.q:.0f} Pa")
        ax_p.semilogx(r.frequency_hz, r.phase_deg, color=line.get_color())
        if r.bandwidth_hz:
            ax_m.plot(r.bandwidth_hz, 20 * np.log10(r.dc_gain / np.sqrt(2)), "o",
                      color=line.get_color(), ms=4)
    ax_m.set(ylabel="|α/θ_cmd| [dB]", ylim=(-40, 15))
    ax_p.axhline(-90.0, color="k", lw=0.8, ls=":")
    ax_p.set(xlabel="frequency [Hz]", ylabel="phase [deg]", ylim=(-360, 90))
    for ax in (ax_m, ax_p):
        ax.grid(True, which="both", alpha=0.3)
    _legend(fig, ax_m)
    _save(plt, fig, path, suptitle=title)


def plot_loop_envelope(env, path, title=None):
    """Altitude vs airspeed: open-loop flutter boundary and the closed loop's
    stability boundaries (onset of instability and return to stability)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 5))
    ol = env["open_loop"]
    ax.plot([p["speed"] for p in ol], [p["altitude"] / 1000 for p in ol], "o-",
            label="open loop: flutter")
    for kind, marker in (("unstable", "s"), ("stable", "^")):
        pts = [(b["speed"], row["altitude"] / 1000) for row in env["closed_loop"]
               for b in row["boundaries"] if b["becomes"] == kind]
        if pts:
            ax.plot(*zip(*pts), marker, ls="none",
                    label=f"closed loop: becomes {kind} (increasing U)")
    ax.set(xlabel="airspeed U [m/s]", ylabel="altitude [km]", title=title)
    ax.grid(True, alpha=0.3)
    _legend(fig, ax)
    _save(plt, fig, path)


def plot_q_study(summary, path, title=None):
    """Upper and lower closed-loop limits against q_cont and against q_dist."""
    plt = _pyplot()
    panels = [(key, xlabel) for key, xlabel in (("q_cont", "design point q_cont [Pa]"),
                                                ("q_dist", "robustness range q_dist [Pa]"))
              if summary[key]]
    fig, axes = plt.subplots(1, len(panels), figsize=(6 * len(panels), 4.6), squeeze=False)
    for ax, (key, xlabel) in zip(axes[0], panels):
        rows = [r for r in summary[key] if "error" not in r]
        x = [r[key] for r in rows]
        for side, marker in (("upper", "o-"), ("lower", "s-")):
            y = [r[f"q_{side}"] if r[f"q_{side}"] is not None else np.nan for r in rows]
            ax.plot(x, y, marker, label=f"{side} instability")
        if key == "q_cont":
            ax.plot(x, x, "k:", lw=0.8, label="q = q_cont")
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set(xlabel=xlabel, ylabel="instability q [Pa]")
        ax.grid(True, alpha=0.3)
    _legend(fig, *axes[0])
    _save(plt, fig, path, suptitle=title)


def plot_loop_mach_lines(lines, path, title=None):
    """Per Mach: open-loop match point and the closed loop's stability boundaries, in
    the altitude–dynamic pressure plane."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 5))
    for ln in lines:
        mp = ln["open_loop_match"]
        color = None
        if mp["altitude"] is not None:
            line, = ax.plot([mp["q"] / 1000], [mp["altitude"] / 1000], "o",
                            label=f"M {ln['mach']:g}: open-loop match point")
            color = line.get_color()
        for b in ln["boundaries"]:
            ax.plot([b["q"] / 1000], [b["altitude"] / 1000],
                    "s" if b["becomes"] == "unstable" else "^", color=color, mfc="none",
                    label=f"M {ln['mach']:g}: closed loop becomes {b['becomes']} (descending)")
    ax.set(xlabel="dynamic pressure q [kPa]", ylabel="altitude [km]", title=title)
    ax.grid(True, alpha=0.3)
    _legend(fig, ax, fontsize=7)
    _save(plt, fig, path)


def plot_simulation(result, path, title=None):
    """Time histories of a simulation (fin pitch, shaft, spring deflection with the
    freeplay band, plunge or current) and the spectrum of the deflection over the last
    quarter of the run."""
    from ..simulation.simulate import DEG, _fft_peak

    plt = _pyplot()
    h = result.history
    t = h["t"]
    fig, axes = plt.subplots(2, 2, figsize=(13, 7.5))
    ax_a, ax_g, ax_c, ax_f = axes.ravel()
    ax_a.plot(t, h["alpha"] * DEG, lw=0.8, label="α (fin pitch)")
    if result.loop != "aeroelastic":
        ax_a.plot(t, h["theta"] * DEG, lw=0.8, label="θ (shaft)")
        ax_a.plot(t, h["command"] * DEG, "k:", lw=0.8, label="command")
    ax_a.set(xlabel="time [s]", ylabel="angle [deg]")
    ax_g.plot(t, h["gap"] * DEG, lw=0.8, label="α − θ")
    if result.freeplay_deg > 0:
        for s_ in (1, -1):
            ax_g.axhline(s_ * result.freeplay_deg, color="r", ls="--", lw=0.8,
                         label="±δ" if s_ > 0 else None)
    ax_g.set(xlabel="time [s]", ylabel="spring deflection α − θ [deg]")
    if result.loop == "aeroelastic":
        ax_c.plot(t, h["h"] * 1000, lw=0.8, label="h")
        ax_c.set(xlabel="time [s]", ylabel="plunge h [mm]")
    else:
        ax_c.plot(t, h["current"], lw=0.8, label="current")
        ax_c.set(xlabel="time [s]", ylabel="motor current [A]")
    _, f, Y = _fft_peak(t, h["gap"] * DEG)
    if f.size:
        ax_f.semilogy(f, np.maximum(Y, 1e-300), lw=0.8)
        top = result.lco.frequency_hz * 10 if result.lco and result.lco.frequency_hz else 50.0
        ax_f.set(xlim=(0, top), ylim=(max(Y.max(), 1e-300) * 1e-7, max(Y.max(), 1e-300) * 3))
    ax_f.set(xlabel="frequency [Hz]", ylabel="|α − θ| spectrum [deg]",
             title="last 25 % of the run (Hann window)")
    for ax in axes.ravel():
        ax.grid(True, alpha=0.3)
    _legend(fig, ax_a, ax_g)
    status = "" if result.completed else " — PARTIAL (integration failed)"
    _save(plt, fig, path, suptitle=(title or f"{result.model}: {result.loop} simulation at "
                                   f"q = {result.q:.1f} Pa, δ = {result.freeplay_deg:g}°")
          + status)


def plot_lco_sweep(sweep, path, title=None):
    """LCO amplitude vs q from time simulation (filled) beside the describing function's
    stable (line) and unstable (crosses) branches, one colour per freeplay."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 5.5))
    for d in sorted({p.freeplay_deg for p in sweep.points}):
        pts = sweep.curve(d)
        xs = [p.q for p in pts for _ in p.df_stable_deg]
        ys = [a for p in pts for a in p.df_stable_deg]
        line, = ax.plot(xs, ys, "-", lw=1, label=f"δ = {d:g}° DF stable")
        xu = [p.q for p in pts for _ in p.df_unstable_deg]
        yu = [a for p in pts for a in p.df_unstable_deg]
        if xu:
            ax.plot(xu, yu, "x", ms=4, color=line.get_color(), label=f"δ = {d:g}° DF unstable")
        lc = [p for p in pts if p.status == "lco"]
        if lc:
            ax.errorbar([p.q for p in lc], [p.amplitude_deg for p in lc],
                        yerr=[p.tolerance_deg if p.tolerance_deg is not None and
                              np.isfinite(p.tolerance_deg) else 0.0 for p in lc],
                        fmt="o", ms=4, color=line.get_color(), capsize=2,
                        label=f"δ = {d:g}° simulation (± DF bound)")
    ax.set(xlabel="dynamic pressure q [Pa]", ylabel="LCO amplitude α − θ [deg]",
           yscale="log", title=title or f"{sweep.model}: LCO amplitude, simulation vs DF")
    ax.grid(True, which="both", alpha=0.3)
    _legend(fig, ax, fontsize=7)
    _save(plt, fig, path)



def plot_step_runs(runs, path, title=None):
    """Fin pitch α(t) of closed-loop runs (records with ``history`` t/alpha/command in
    SI), one panel per dynamic pressure, the command dotted."""
    plt = _pyplot()
    qs = sorted({r["q"] for r in runs})
    fig, axes = plt.subplots(1, len(qs), figsize=(6 * len(qs), 4.4), squeeze=False)
    for ax, q in zip(axes[0], qs):
        cmd_drawn = False
        for r in (r for r in runs if r["q"] == q):
            h = r["history"]
            label = f"{r['sensor']} sensor, δ = {r['freeplay_deg']:g}°"
            ax.plot(h["t"], np.degrees(h["alpha"]), lw=0.9, label=label)
            if not cmd_drawn:
                ax.plot(h["t"], np.degrees(h["command"]), "k:", lw=0.8, label="command")
                cmd_drawn = True
        ax.set(xlabel="time [s]", ylabel="fin pitch α [deg]", title=f"q = {q:.0f} Pa")
        ax.grid(True, alpha=0.3)
    _legend(fig, *axes[0], fontsize=7)
    _save(plt, fig, path, suptitle=title)


def plot_envelope_overlay(open_loop, loops, path, title=None):
    """Incompressible regime: the open-loop flutter envelope and, per controller, the
    closed loop's first loss of stability with increasing airspeed at each altitude.
    ``loops``: [(label, closed_loop_envelope rows)]."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 5.5))
    ax.plot([p["speed"] for p in open_loop], [p["altitude"] / 1000 for p in open_loop], "k-o",
            ms=3, lw=1.5, label="open loop: flutter")
    for label, rows in loops:
        pts = []
        for row in rows:
            first = next((b for b in row["boundaries"] if b["becomes"] == "unstable"), None)
            if first is not None and not row["unstable_at_start"]:
                pts.append((first["speed"], row["altitude"] / 1000))
        if pts:
            ax.plot(*zip(*pts), "-s", ms=3, lw=1, label=label)
    ax.set(xlabel=_AXIS["speed"], ylabel="altitude [km]",
           title=title or "first instability with increasing airspeed")
    ax.grid(True, alpha=0.3)
    _legend(fig, ax, fontsize=7)
    _save(plt, fig, path)


def plot_mach_line_overlay(loops, path, title=None):
    """Compressible regimes: per Mach line, the open-loop match point and each
    controller's highest altitude where the closed loop becomes unstable descending.
    ``loops``: [(label, closed_loop_mach_lines rows)]."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 5.5))
    drawn = set()
    for label, lines in loops:
        xs, ys = [], []
        for ln in lines:
            mp = ln["open_loop_match"]
            if mp["altitude"] is not None and ln["mach"] not in drawn:
                ax.plot([ln["mach"]], [mp["altitude"] / 1000], "ko", ms=5,
                        label="open-loop match point" if not drawn else None)
                drawn.add(ln["mach"])
            first = next((b for b in ln["boundaries"] if b["becomes"] == "unstable"), None)
            if first is not None:
                xs.append(ln["mach"])
                ys.append(first["altitude"] / 1000)
        if xs:
            ax.plot(xs, ys, "-s", ms=4, mfc="none", label=f"{label}: closed loop")
    ax.set(xlabel="Mach number [-]", ylabel="instability altitude [km]",
           title=title or "closed-loop instability altitude per Mach (descending)")
    ax.grid(True, alpha=0.3)
    _legend(fig, ax, fontsize=7)
    _save(plt, fig, path)


def plot_vg(result, clear, path, title=None):
    """V-g/V-f (or q-g/q-f) of a sweep: structural damping g = 2ζ (> 0 stable) and
    frequency of each oscillatory mode vs the swept quantity, with the clearance lines of
    ``clear`` (:func:`asecli.engine.clearance.clearance`): g required, the limit and
    the required flutter margin."""
    from ..engine.clearance import structural_damping

    plt = _pyplot()
    fig, (ax_g, ax_f) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    x = result.values
    key = clear["criterion"]["applies_to"]
    for m in result.modes:
        if not np.any(np.abs(m.eigenvalues.imag) > 1e-6 * np.abs(m.eigenvalues)):
            continue  # real roots (aerodynamic lags): no damping coefficient
        line, = ax_g.plot(x, structural_damping(m.eigenvalues), label=m.label)
        ax_f.plot(x, m.frequency_hz, color=line.get_color())
    g_req = clear["criterion"]["g_required"]
    ax_g.axhline(0.0, color="k", lw=0.8)
    ax_g.axhline(g_req, color="tab:red", ls=":", lw=1.0, label=f"g required = {g_req:g}")
    unit = "Pa" if key == "q" else "m/s"
    for ax in (ax_g, ax_f):
        ax.axvline(clear[f"limit_{key}"], color="k", ls="--", lw=0.8,
                   label=f"limit {clear[f'limit_{key}']:.4g} {unit}")
        ax.axvline(clear[f"required_flutter_{key}"], color="tab:red", ls="--", lw=0.8,
                   label=f"required flutter margin {clear[f'required_flutter_{key}']:.4g} {unit}")
        if clear[f"flutter_{key}"] is not None:
            ax.axvline(clear[f"flutter_{key}"], color="tab:purple", ls="-.", lw=0.8,
                       label=f"flutter {clear[f'flutter_{key}']:.4g} {unit}")
        ax.grid(True, alpha=0.3)
    ax_g.set(ylabel="structural damping g = 2ζ [-] (g > 0 stable)",
             ylim=(min(-0.1, ax_g.get_ylim()[0]), min(max(0.3, 4 * g_req), 2.05)))
    ax_f.set(xlabel=_AXIS[result.vary], ylabel="frequency [Hz]")
    verdict = "PASS" if clear["pass"] else "FAIL"
    _legend(fig, ax_g, ax_f)
    _save(plt, fig, path, suptitle=title or f"{result.model}: {'q' if key == 'q' else 'V'}-g "
          f"and {'q' if key == 'q' else 'V'}-f, clearance {verdict}")


def plot_nyquist_nichols(data, path, title=None):
    """Nyquist (Re/Im of L(jω), ω ≥ 0 solid, ω ≤ 0 dotted, the critical point −1 and the
    unit circle) and Nichols (phase [deg] vs gain [dB], critical point (−180°, 0 dB)) of
    the loop transfers in ``data`` (dicts of :func:`asecli.closedloop.margins.nyquist_data`)."""
    plt = _pyplot()
    fig, (ax_n, ax_c) = plt.subplots(1, 2, figsize=(12, 5))
    t = np.linspace(0, 2 * np.pi, 361)
    ax_n.plot(np.cos(t), np.sin(t), color="0.6", lw=0.8, label="unit circle")
    for d in data:
        L = np.asarray(d["re"]) + 1j * np.asarray(d["im"])
        line, = ax_n.plot(L.real, L.imag, lw=1.2, label=f"q = {d['q']:.0f} Pa")
        ax_n.plot(L.real, -L.imag, ":", lw=0.8, color=line.get_color())
        phase = np.degrees(np.unwrap(np.angle(L)))
        phase -= 360.0 * np.round((phase[0] + 180.0) / 360.0)  # start within ±180° of −180°
        ax_c.plot(phase, 20 * np.log10(np.abs(L)), color=line.get_color())
    ax_n.plot([-1], [0], "r+", ms=12, mew=2, label="critical point")
    lo, hi = ax_c.get_xlim()
    crit = np.arange(-180.0 + 360.0 * np.ceil((lo + 180.0) / 360.0), hi, 360.0)
    ax_c.plot(crit, np.zeros_like(crit), "r+", ms=12, mew=2)  # −180° + k·360°
    ax_n.set(xlabel="Re L(jω) [-]", ylabel="Im L(jω) [-]", title="Nyquist", xlim=(-3, 3),
             ylim=(-3, 3), aspect="equal")
    ax_c.set(xlabel="phase of L(jω) [deg]", ylabel="gain of L(jω) [dB]", title="Nichols",
             ylim=(-40, 40))
    for ax in (ax_n, ax_c):
        ax.grid(True, alpha=0.3)
    _legend(fig, ax_n)
    _save(plt, fig, path, suptitle=title or "Loop broken at the actuator current input")
