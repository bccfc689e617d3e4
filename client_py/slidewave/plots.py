"""Pictures: run-up curves, particle frames coloured by material or speed
(terrain wall particles in grey), and the sweep plot of maximum run-up
against filling level (the paper's Fig. 9)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

MATERIAL_COLOURS = ["tab:blue", "tab:brown", "tab:orange", "tab:green", "tab:red", "tab:purple"]


def runup_figure(time: np.ndarray, runup: np.ndarray, path: str | Path, title: str = "",
                 names: list[str] | None = None, tops: list | None = None) -> Path:
    """Run-up per bank against time; `tops[k]`, when given, is the top of bank
    k above its still water (m), drawn dashed: a run-up that flattens there is
    the bank's end, not the wave's height (the water goes over)."""
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for k in range(runup.shape[1]):
        col = np.where(np.isfinite(runup[:, k]), runup[:, k], np.nan)
        name = names[k] if names and k < len(names) else f"bank{k}"
        line, = ax.plot(time, col, label=name)
        top = tops[k] if tops and k < len(tops) else None
        if top is not None and np.isfinite(top):
            ax.axhline(top, ls="--", lw=0.8, color=line.get_color(), label=f"top of {name}")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("run-up (m above still water)")
    ax.grid(alpha=0.3)
    if runup.shape[1]:
        ax.legend()
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return Path(path)


def body_figure(time: np.ndarray, bodies: np.ndarray, path: str | Path, title: str = "",
                names: list[str] | None = None) -> Path:
    """Rigid bodies against time: centre of mass, angle, speed (bodies as in
    Client.bodies: (T, bodies, 11)); `names` labels them (else by index)."""
    fig, axs = plt.subplots(1, 3, figsize=(12, 3.5))
    for k in range(bodies.shape[1]):
        b = bodies[:, k, :]
        name = names[k] if names and k < len(names) else f"body{k}"
        axs[0].plot(time, b[:, 0], label=f"x, {name}")
        axs[0].plot(time, b[:, 1], "--", label=f"z, {name}")
        axs[1].plot(time, np.degrees(b[:, 2]), label=name)
        axs[2].plot(time, np.hypot(b[:, 3], b[:, 4]), label=name)
    for ax, lab in zip(axs, ("centre of mass (m)", "angle (deg)", "speed (m/s)")):
        ax.set_xlabel("t (s)")
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return Path(path)


def frame(snap: dict, path: str | Path, colour: str = "material", title: str = "",
          limits: tuple | None = None, materials: list[str] | None = None) -> Path:
    """One snapshot (Client.snapshot or Result.snapshot arrays) as a PNG;
    `materials` names the materials in the legend (else by index)."""
    r, kind = snap["position"], snap["kind"]
    wall, fluid, body = kind == 1, kind == 0, kind == 3
    fig, ax = plt.subplots(figsize=(10, 4.5))
    ax.scatter(r[wall, 0], r[wall, 1], s=0.6, c="0.6", label="terrain")
    if body.any():
        ax.scatter(r[body, 0], r[body, 1], s=1.5, c="k", label="rigid body")
    if colour == "speed":
        v = snap["velocity"][fluid]
        sc = ax.scatter(r[fluid, 0], r[fluid, 1], s=2, c=np.hypot(v[:, 0], v[:, 1]), cmap="viridis")
        fig.colorbar(sc, ax=ax, label="speed (m/s)")
    else:
        mat = snap["material"]
        for m in np.unique(mat[fluid]):
            sel = fluid & (mat == m)
            ax.scatter(r[sel, 0], r[sel, 1], s=2, c=MATERIAL_COLOURS[int(m) % len(MATERIAL_COLOURS)],
                       label=(materials[int(m)] if materials and int(m) < len(materials)
                              else f"material {int(m)}"))
        ax.legend(loc="upper right", markerscale=5)
    if limits:
        ax.set_xlim(limits[0], limits[1])
        ax.set_ylim(limits[2], limits[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.set_title(title or f"t = {snap.get('time', 0.0):.2f} s")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return Path(path)


def _axis_label(key: str) -> str:
    """A varied parameter's axis label, with its unit where the name gives it."""
    units = {"water_level": "water level (m a.s.l.)", "slide.volume": "slide volume (m3)",
             "slide.width": "slide width (m)", "dx": "particle spacing dx (m)",
             "duration": "duration (s)"}
    return units.get(key, key)


def sweep_figure(rows: list[dict], x_key: str, path: str | Path, group_keys: list[str]) -> Path:
    """Maximum run-up against x_key (e.g. the filling level), one line per
    combination of the other varied parameters; beside it, when the rows have
    it, the elevation the wave reached (m a.s.l.). Open markers: runs in which
    water passed the first crest probe, whose run-up the crest may have capped."""
    both = any(r.get("max_elevation") is not None for r in rows)
    fig, axes = plt.subplots(1, 2 if both else 1, figsize=(11 if both else 7, 4), squeeze=False)
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault(tuple(r[k] for k in group_keys), []).append(r)
    keys = [("max_runup", "maximum run-up (m above still water)")]
    if both:
        keys.append(("max_elevation", "highest elevation reached on the bank (m a.s.l.)"))
    any_over = False
    for ax, (key, ylabel) in zip(axes[0], keys):
        for n, (group, rs) in enumerate(sorted(groups.items(), key=lambda kv: str(kv[0]))):
            rs = sorted((r for r in rs if r.get(key) is not None), key=lambda r: r[x_key])
            label = ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}"
                              for k, v in zip(group_keys, group)) or "run-up"
            colour = f"C{n % 10}"
            ax.plot([r[x_key] for r in rs], [r[key] for r in rs], "-", color=colour, label=label)
            for r in rs:
                over = (r.get("overtopping") or 0.0) > 0.0
                any_over = any_over or over
                ax.plot(r[x_key], r[key], "o", color=colour, markerfacecolor="white" if over else colour)
        ax.set_xlabel(_axis_label(x_key))
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    if any_over:
        axes[0][0].plot([], [], "o", color="grey", markerfacecolor="white",
                        label="water passed the crest probe")
    axes[0][0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return Path(path)


def safe_level_figure(evaluations: list, limit: float | None, safe: float | None,
                      unsafe: float | None,
                      path: str | Path, title: str = "") -> Path:
    """safe-level's runs: the elevation the wave reached against the filling
    level, safe ones filled, unsafe ones as crosses, open circles where water
    passed a crest probe; the limit dashed, the answer's bracket shaded."""
    fig, ax = plt.subplots(figsize=(7, 4))
    ev = sorted(evaluations, key=lambda e: e.level)
    ax.plot([e.level for e in ev], [e.elevation for e in ev], "-", color="0.6", lw=0.8)
    for e in ev:
        over = e.overtopping > 0.0
        if e.safe:
            ax.plot(e.level, e.elevation, "o", color="tab:green",
                    markerfacecolor="white" if over else "tab:green")
        else:
            ax.plot(e.level, e.elevation, "x", color="tab:red", ms=8, mew=2)
    if limit is not None:  # None: no limit on the bank (gauges or overtopping decide)
        ax.axhline(limit, ls="--", color="tab:red", lw=1, label=f"limit {limit:g} m")
    if safe is not None and unsafe is not None:
        ax.axvspan(safe, unsafe, color="tab:orange", alpha=0.25,
                   label=f"highest safe level {safe:.6g} m (unsafe at {unsafe:.6g} m)")
    elif safe is not None:
        ax.axvline(safe, color="tab:green", lw=1, label=f"safe up to {safe:.6g} m (the whole range)")
    else:
        ax.plot([], [], " ", label="no safe level in the range")
    ax.plot([], [], "o", color="tab:green", label="safe")
    ax.plot([], [], "x", color="tab:red", mew=2, label="unsafe")
    if any(e.overtopping > 0.0 for e in ev):
        ax.plot([], [], "o", color="tab:green", markerfacecolor="white",
                label="water passed a crest probe")
    ax.set_xlabel(_axis_label("water_level"))
    ax.set_ylabel("highest elevation reached on the bank (m a.s.l.)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return Path(path)


def _halfway(line: np.ndarray) -> np.ndarray:
    """The point halfway along a polyline."""
    lengths = np.hypot(*np.diff(line, axis=0).T)
    at = np.concatenate([[0.0], np.cumsum(lengths)])
    half = 0.5 * at[-1]
    return np.array([np.interp(half, at, line[:, 0]), np.interp(half, at, line[:, 1])])


def body_outlines(body: dict) -> list[np.ndarray]:
    """The outline of each shape of a scenario's rigid body (its JSON form),
    as an (N, 2) array of x, z: a circle as 64 points, a box's four corners
    turned by its angle (rad, counter-clockwise), a polygon's vertices."""
    out = []
    for shape in body.get("shapes", []):
        if "circle" in shape:
            c, r = shape["circle"].get("center", {}), shape["circle"].get("radius", 0.0)
            a = np.linspace(0.0, 2.0 * np.pi, 64, endpoint=False)
            out.append(np.column_stack([c.get("x", 0.0) + r * np.cos(a),
                                        c.get("z", 0.0) + r * np.sin(a)]))
        elif "box" in shape:
            b = shape["box"]
            c, phi = b.get("center", {}), b.get("angle", 0.0)
            u = np.array([np.cos(phi), np.sin(phi)]) * 0.5 * b.get("width", 0.0)
            v = np.array([-np.sin(phi), np.cos(phi)]) * 0.5 * b.get("height", 0.0)
            centre = np.array([c.get("x", 0.0), c.get("z", 0.0)])
            out.append(np.array([centre - u - v, centre + u - v, centre + u + v, centre - u + v]))
        elif "polygon" in shape:
            out.append(np.array([[p.get("x", 0.0), p.get("z", 0.0)]
                                 for p in shape["polygon"].get("vertices", [])]).reshape(-1, 2))
    return [o for o in out if len(o) >= 3]


def site_figure(case: dict, path: str | Path, title: str = "") -> Path:
    """A site case as it is given, before anything runs (no server): the
    ground, the filling level, the banks named, each slide (a polygon filled;
    a layer as the stretch of its bank between its elevations, its volume
    said: its thickness is fitted by the server), each rigid body's shapes
    where they start, the gauges and crests (a dam drawn to its elevation).
    To check a surveyed section, a slide cut along its failure surface or a
    block set down on a bank before queueing runs."""
    site = case.get("site") or {}
    from slidewave.scenario import _alias, ground_points

    ground = np.array(ground_points(case)).reshape(-1, 2)
    if len(ground) < 2:
        raise ValueError("the case has no site ground to draw")
    fig, ax = plt.subplots(figsize=(11, 5))
    bottom = ground[:, 1].min() - 0.05 * np.ptp(ground[:, 1]) - 1e-9
    ax.fill_between(ground[:, 0], ground[:, 1], bottom, color="0.85", lw=0)
    ax.plot(ground[:, 0], ground[:, 1], "k-", lw=1, label="ground")
    level = site.get("water_level")
    if level is not None:
        ax.axhline(level, color="tab:blue", ls="--", lw=1, label=f"filling level {level:g} m")
    banks = {}
    for k, b in enumerate(site.get("banks", [])):
        name = b.get("name") or f"bank{k}"
        i, j = int(b.get(_alias(b, "first_point"), 0)), int(b.get(_alias(b, "last_point"), 0))
        if 0 <= i < j < len(ground):
            banks[name] = ground[i:j + 1]
            ax.annotate(name, _halfway(banks[name]), textcoords="offset points", xytext=(4, -12),
                        fontsize=8)
    for n, ls in enumerate(case.get("landslides", [])):
        colour = "tab:brown"
        if "polygon" in ls:
            poly = np.array([[p.get("x", 0.0), p.get("z", 0.0)]
                             for p in ls["polygon"].get("vertices", [])])
            if len(poly) >= 3:
                ax.fill(poly[:, 0], poly[:, 1], color=colour, alpha=0.7,
                        label=f"slide {n} ({ls.get('material', '')})")
        elif "layer" in ls and ls["layer"].get("bank") in banks:
            lay, bank = ls["layer"], banks[ls["layer"]["bank"]]
            lo, hi = lay.get("z_bottom", -np.inf), lay.get("z_top", np.inf)
            label = (f"slide {n}: a layer of {lay.get('volume', 0):.3g} m3 over "
                     f"{lay.get('width', 0):g} m on {lay['bank']}, {lo:g}-{hi:g} m")
            for a, b in zip(bank[:-1], bank[1:]):  # each segment's part within the band
                za, zb = a[1], b[1]
                if za == zb:
                    t0, t1 = (0.0, 1.0) if lo <= za <= hi else (1.0, 0.0)
                else:
                    ta, tb = (lo - za) / (zb - za), (hi - za) / (zb - za)
                    t0, t1 = max(0.0, min(ta, tb)), min(1.0, max(ta, tb))
                if t1 > t0:
                    seg = np.array([a + t0 * (b - a), a + t1 * (b - a)])
                    ax.plot(seg[:, 0], seg[:, 1], "-", color=colour, lw=4, alpha=0.8, label=label)
                    label = None
    for n, body in enumerate(case.get("bodies", [])):
        label = f"body {body.get('name') or f'body{n}'} ({body.get('density', 0):g} kg/m3)"
        for outline in body_outlines(body):
            ax.fill(outline[:, 0], outline[:, 1], color="0.25", alpha=0.8, label=label)
            label = None
    probes = case.get("probes") or {}
    for k, g in enumerate(probes.get("gauges", [])):
        ax.axvline(g.get("x", 0.0), color="tab:green", ls=":", lw=1,
                   label="gauges" if k == 0 else None)
    for k, c in enumerate(probes.get("crests", [])):
        x = c.get("x", 0.0)
        if c.get("elevation") is not None:
            z0 = float(np.interp(x, ground[:, 0], ground[:, 1]))
            ax.plot([x, x], [z0, c["elevation"]], color="0.3", lw=4,
                    label=f"dam crest {c['elevation']:g} m" if k == 0 else None)
        else:
            ax.axvline(x, color="tab:red", ls="-.", lw=1, label="crests" if k == 0 else None)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.set_title(title or case.get("name", ""))
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return Path(path)


def envelope_figure(curves: list[dict], path: str | Path, title: str = "") -> Path:
    """The water's highest surface along the section (Result.envelope), one
    curve per result (dict: label, x, elevation, and optionally water_level,
    marks [(x, elevation)] read with --at, ground at x, dams [(x, foot,
    crest)]), over the ground before the event (and its dams) of the first
    that has one; each still-water level dashed in its curve's colour."""
    fig, ax = plt.subplots(figsize=(9, 4), dpi=110)
    ground = next((c for c in curves if c.get("ground") is not None), None)
    if ground is not None:
        x, g = ground["x"], ground["ground"]
        ok = np.isfinite(g)
        ax.fill_between(x[ok], g[ok], np.nanmin(g) - 0.05 * np.ptp(g[ok]), color="0.8",
                        label="ground before the event")
        ax.plot(x[ok], g[ok], color="0.35", lw=1.0)
        for k, (dx_, z0, z1) in enumerate(ground.get("dams", [])):  # crests with an elevation
            ax.plot([dx_, dx_], [z0, z1], color="0.3", lw=4,
                    label=f"dam crest {z1:g} m" if k == 0 else None)
    colours = ["tab:red", "tab:blue", "tab:green", "tab:purple", "tab:orange", "tab:brown"]
    for k, c in enumerate(curves):
        colour = colours[k % len(colours)]
        ax.plot(c["x"], c["elevation"], color=colour, lw=1.4,
                label=f"highest water surface{': ' + c['label'] if len(curves) > 1 else ''}")
        if c.get("water_level") is not None:
            ax.axhline(c["water_level"], color=colour, lw=0.8, ls="--",
                       label="still water" + (f": {c['label']}" if len(curves) > 1 else ""))
        for mx, mz in c.get("marks", []):
            if np.isfinite(mz):
                ax.plot([mx], [mz], "o", color=colour, ms=4)
                ax.annotate(f"{mz:.2f} m", (mx, mz), textcoords="offset points",
                            xytext=(4, 6 + 10 * k), fontsize=8, color=colour)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("elevation (m)")
    if title:
        ax.set_title(title)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return Path(path)
