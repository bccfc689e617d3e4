"""Read a slidewave result file (one HDF5 file per run).

    >>> r = Result("out/dambreak.h5")
    >>> r.time, r.front            # probe time series as numpy arrays
    >>> s = r.snapshot(-1)         # last snapshot: positions, velocities, ...

Run as ``python -m slidewave FILE`` for a summary.
"""

from __future__ import annotations

import argparse
import json
import errno
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from slidewave.safety import bank_tops, capped_text
from slidewave.types import Envelope  # noqa: F401  (Result.envelope; it was defined here)

_MARTIN_MOYCE = Path(__file__).resolve().parents[2] / "tests/data/martin_moyce_1952_front.csv"
_KOSHIZUKA_OKA = Path(__file__).resolve().parents[2] / "tests/data/koshizuka_oka_1996_front.csv"


@dataclass
class Snapshot:
    """The real particles (fluid and wall) at one instant."""

    index: int
    time: float
    step: int
    position: np.ndarray  # (n, 2): x, z in metres
    velocity: np.ndarray  # (n, 2)
    density: np.ndarray
    pressure: np.ndarray
    mass: np.ndarray
    material: np.ndarray
    kind: np.ndarray  # 0 fluid, 1 wall, 3 rigid-body particle
    id: np.ndarray

    @property
    def fluid(self) -> np.ndarray:
        """Boolean mask of the fluid particles."""
        return self.kind == 0


@dataclass
class Deposit:
    """Where each material lies at the end (the file's /deposit, taken from the
    last snapshot): per column of width dx, the top of the material's fluid
    particles (centre + dx/2), m; NaN where the column holds none of it."""

    x: np.ndarray            # column centres, m
    top: dict[str, np.ndarray]  # by material name
    dx: float

    def extent(self, material: str) -> tuple[float, float] | None:
        """The x range of the columns that hold the material (edges), or None."""
        k = np.nonzero(np.isfinite(self.top[material]))[0]
        if len(k) == 0:
            return None
        return float(self.x[k[0]] - 0.5 * self.dx), float(self.x[k[-1]] + 0.5 * self.dx)

    def thickness(self, material: str, ground: np.ndarray) -> np.ndarray:
        """Its top above `ground` (elevations at x), m: NaN where it is absent.
        Where water or another material lies under it, that is counted too."""
        return self.top[material] - ground


def site_ground(scenario: dict, x: np.ndarray) -> np.ndarray | None:
    """A scenario's ground elevation at x (its site's profile before the
    event), NaN beyond its ends; None for a case without a site."""
    pts = scenario.get("site", {}).get("ground", [])
    if len(pts) < 2:
        return None
    gx = np.array([float(p.get("x", 0.0)) for p in pts])
    gz = np.array([float(p.get("z", 0.0)) for p in pts])
    return np.interp(x, gx, gz, left=np.nan, right=np.nan)


class Result:
    """A slidewave result file, read lazily with h5py."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._f = h5py.File(self.path, "r")
        if self._f.attrs.get("format", b"") not in (b"slidewave-result", "slidewave-result"):
            raise ValueError(f"{self.path} is not a slidewave result file")
        s = self._f["series"]
        self.time: np.ndarray = s["time"][:]
        self.step: np.ndarray = s["step"][:]
        self.dt: np.ndarray = s["dt"][:]
        self.front: np.ndarray = s["front"][:]
        self.gauges: np.ndarray = s["gauges"][:]
        self.kinetic_energy: np.ndarray = s["kinetic_energy"][:]
        self.potential_energy: np.ndarray = s["potential_energy"][:]
        # The elastic energy of the weakly compressible fluid per material
        # (docs/physics.md, "Energy"); NaN in files written before 2026-12-25
        # (eleventh session), which do not have it.
        self.internal_energy: np.ndarray = (s["internal_energy"][:] if "internal_energy" in s
                                            else np.full(self.kinetic_energy.shape, np.nan))
        # The internal energy that densities set outside eq. (8) (the pressure
        # floor's clip, spray, lone particles at the ambient pressure) have put
        # in (+) or taken out (-) since the start, per material (docs/physics.md,
        # "Energy"); NaN in files written before 2026-12-25 (thirteenth session).
        self.reset_energy: np.ndarray = (s["reset_energy"][:] if "reset_energy" in s
                                         else np.full(self.kinetic_energy.shape, np.nan))
        # The work of the boundaries' pressure (wall, body and boundary-image
        # particles, whose pressure is extrapolated from the fluid) on each
        # material since the start, J/m, with a body's side of it (docs/
        # physics.md, "Energy"); 0 in a case with none; NaN in files written
        # before 2026-12-25 (fourteenth session).
        self.wall_work: np.ndarray = (s["wall_work"][:] if "wall_work" in s
                                      else np.full(self.kinetic_energy.shape, np.nan))
        # The kinetic and internal energy the particles removed so far (out
        # through an open side) took with them, per material, J/m; NaN in
        # files written before 2026-12-25 (thirteenth session).
        self.removed_energy: np.ndarray = (s["removed_energy"][:] if "removed_energy" in s
                                           else np.full(self.kinetic_energy.shape, np.nan))
        # ... and their potential energy where they left (as potential_energy):
        # the two summed are the potential energy of every particle.
        self.removed_potential_energy: np.ndarray = (
            s["removed_potential_energy"][:] if "removed_potential_energy" in s
            else np.full(self.kinetic_energy.shape, np.nan))
        self.removed: np.ndarray = s["removed"][:]
        # Run-up per bank (m above still water; -inf while dry) and overtopping
        # volume per crest (m2 per m); empty columns in files without them.
        self.runup: np.ndarray = s["runup"][:] if "runup" in s else np.zeros((len(self.time), 0))
        self.overtopping: np.ndarray = (s["overtopping"][:] if "overtopping" in s
                                        else np.zeros((len(self.time), 0)))
        # Rigid bodies: (samples, bodies, 9) with columns x, z, angle, vx, vz,
        # omega, force_x, force_z, torque, and their kinetic energy (samples, bodies).
        self.bodies: np.ndarray = (s["bodies"][:] if "bodies" in s
                                   else np.zeros((len(self.time), 0, 9)))
        self.body_kinetic_energy: np.ndarray = (s["body_kinetic_energy"][:] if "body_kinetic_energy" in s
                                                else np.zeros((len(self.time), 0)))
        # The work the contacts (walls, terrain, other bodies) have done on each
        # body since the start, J/m (docs/physics.md, "Energy"); NaN in files
        # with bodies written before 2026-12-25 (twelfth session).
        self.body_contact_work: np.ndarray = (
            s["body_contact_work"][:] if "body_contact_work" in s
            else np.full(self.body_kinetic_energy.shape, np.nan))
        p = self._f["parameters"]
        self.parameters = {k: _plain(v) for k, v in p.attrs.items()}
        self.summary = {k: _plain(v) for k, v in self._f["summary"].attrs.items()} \
            if "summary" in self._f else {}

    def close(self) -> None:
        self._f.close()

    def __enter__(self) -> "Result":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def front_towards_negative(self) -> bool:
        """Whether the front series follows a slide running towards -x (it is
        then the slide's smallest x, and its farthest the series' minimum);
        False in files before 2026-12-23, third session, which do not say."""
        return bool(int(self.parameters.get("front_towards_negative", 0)))

    def farthest_front(self) -> tuple[float, float]:
        """(x, t) of the front's farthest position: the series' largest x, or
        its smallest for a slide running towards -x; NaN without samples."""
        f = np.where(np.isfinite(self.front), self.front, np.nan)
        if not np.isfinite(f).any():
            return math.nan, math.nan
        i = int(np.nanargmin(f) if self.front_towards_negative else np.nanargmax(f))
        return float(f[i]), float(self.time[i])

    @property
    def build(self) -> str | None:
        """The build that started the run ("0.1.0+g<commit>", slidewave-run
        --version); None in a result written before 2026-12-23."""
        b = self._f.attrs.get("slidewave_build")
        return None if b is None else _plain(b)

    @property
    def continued_by_builds(self) -> list[str]:
        """The other builds that ran it on (--resume, --extend, continue_job), in order."""
        b = self._f.attrs.get("continued_by_builds")
        return [] if b is None else [x for x in _plain(b).split(",") if x]

    @property
    def scenario(self) -> dict:
        """The scenario the run was started from (proto3 JSON form)."""
        text = _plain(self._f.attrs.get("scenario_json", "{}"))
        return json.loads(text) if text else {}

    @property
    def deposit(self) -> Deposit | None:
        """The final deposit profile; None in a file whose run has not ended."""
        if "deposit" not in self._f:
            return None
        g = self._f["deposit"]
        names = [m for m in str(self.parameters.get("materials", "")).split(",") if m in g]
        return Deposit(g["x"][:], {m: g[m][:] for m in names}, float(self.parameters["dx"]))

    @property
    def envelope(self) -> Envelope | None:
        """The water's highest surface over the run (Envelope); None in a file
        written before 2026-12-24 (sixth session)."""
        if "envelope" not in self._f:
            return None
        g = self._f["envelope"]
        return Envelope(g["x"][:], g["elevation"][:], g["time"][:], float(g.attrs["dx"]),
                        _plain(g.attrs.get("material", "")), float(g.attrs.get("since", 0.0)))

    def deposit_at(self, index: int) -> Deposit:
        """The deposit profile of any snapshot, by the rule the file's /deposit
        follows for the last one (columns of width dx from the domain's left
        end, the top of each material's fluid particles, centre + dx/2, that
        have at least DEPOSIT_NEIGHBOURS fluid particles of their material
        within 2h: not the strays; files written before 2026-12-22 counted
        every particle, and their /deposit differs from this)."""
        d, s = self.deposit, self.snapshot(index)
        x0 = float(self.parameters["domain_lo"][0])
        names = list(d.top) if d is not None else \
            [m for m in str(self.parameters.get("materials", "")).split(",") if m]
        dx = float(self.parameters["dx"])
        n = len(d.x) if d is not None else int(np.ceil(
            (float(self.parameters["domain_hi"][0]) - x0) / dx - 1e-9))
        near = same_material_neighbours(s.position, s.material, s.fluid,
                                        2.0 * float(self.parameters["h"]))
        top = {}
        for m, name in enumerate(names):
            col = np.full(n, np.nan)
            sel = s.fluid & (s.material == m) & (near >= DEPOSIT_NEIGHBOURS)
            k = np.floor((s.position[sel, 0] - x0) / dx).astype(int)
            ok = (k >= 0) & (k < n)
            np.fmax.at(col, k[ok], s.position[sel, 1][ok] + 0.5 * dx)
            top[name] = col
        return Deposit(x0 + (np.arange(n) + 0.5) * dx, top, dx)

    def ground(self, x: np.ndarray) -> np.ndarray | None:
        """The site's ground elevation at x (the scenario's profile before the
        event), NaN beyond its ends; None for a case without a site."""
        return site_ground(self.scenario, x)

    def shepard(self, index: int) -> np.ndarray:
        """Per fluid particle of snapshot `index` (in the order of
        `snapshot(index).fluid`): the Shepard sum, sum_j (m_j / rho_j) W(r_ij)
        over the snapshot's particles (fluid, terrain wall, body) within the
        kernel's support 2h. It is 1 where the particles fill the area their
        volumes m/rho say (1.005 on the starting lattice at h = 1.5 dx, the
        kernel's quadrature) and below 1 where they fill more: at Pontesei the
        default numerics.stretch_below_pressure_floor gives 0.99-1.00 at 60 s,
        the density clip at the pressure floor (false) 0.864 (docs/physics.md,
        "Volume: the density a stretch leaves"). Low at a free surface, and
        within 2h of a box wall, whose images the snapshots do not keep."""
        return self._kernel_sums(index)[0]

    def _kernel_sums(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        """shepard(index), and each fluid particle's number of neighbours (of
        any kind, itself left out) within 2h."""
        s = self.snapshot(index)
        h = float(self.parameters["h"])
        wendland = str(self.parameters.get("kernel", "wendland_c2")) != "cubic_spline"
        pos, vol = s.position, s.mass / s.density
        fluid = np.flatnonzero(s.fluid)
        out = np.zeros(len(fluid))
        near = np.zeros(len(fluid), dtype=np.int64)
        for rows, j in _cell_pairs(pos, fluid, np.arange(len(pos)), 2.0 * h):
            r = np.hypot(*(pos[fluid[rows]] - pos[j]).T)
            q = r / h
            if wendland:
                w = 7.0 / (4.0 * np.pi * h * h) * np.clip(1.0 - 0.5 * q, 0.0, None) ** 4 * (2.0 * q + 1.0)
            else:
                t = np.clip(2.0 - q, 0.0, None)
                w = 10.0 / (7.0 * np.pi * h * h) * np.where(
                    q < 1.0, 1.0 - 1.5 * q * q + 0.75 * q ** 3, 0.25 * t ** 3)
            out += np.bincount(rows, weights=vol[j] * w, minlength=len(fluid))
            near += np.bincount(rows[(q < 2.0) & (j != fluid[rows])], minlength=len(fluid))
        return out, near

    @property
    def snapshot_count(self) -> int:
        return len(self._f["snapshots"])

    def snapshot(self, index: int) -> Snapshot:
        names = sorted(self._f["snapshots"])
        g = self._f["snapshots"][names[index]]
        return Snapshot(
            index=int(names[index]),
            time=float(g.attrs["time"]),
            step=int(g.attrs["step"]),
            position=g["position"][:],
            velocity=g["velocity"][:],
            density=g["density"][:],
            pressure=g["pressure"][:],
            mass=g["mass"][:],
            material=g["material"][:],
            kind=g["kind"][:],
            id=g["id"][:],
        )


# The particle arrays of a snapshot as the XDMF file gives them to ParaView:
# (name, number type, precision in bytes, components), in the order of the
# C++ writer (solver/io/result_file.cpp, ResultFile::writeXdmf).
_XDMF_ARRAYS = [("velocity", "Float", 8, 2), ("density", "Float", 8, 1),
                ("pressure", "Float", 8, 1), ("mass", "Float", 8, 1),
                ("material", "Int", 4, 1), ("kind", "Int", 4, 1), ("id", "Int", 8, 1)]


def xdmf_text(path: str | Path) -> str:
    """The XDMF file through which ParaView reads the snapshots of the result
    file `path` as a time series, the text slidewave-run writes beside it
    (every snapshot in order at its time, one Polyvertex grid per snapshot,
    pointing into the HDF5 file by its base name, docs/output-format.md)."""
    path = Path(path)
    h5name = path.name
    lines = ['<?xml version="1.0" ?>', '<Xdmf Version="3.0">', ' <Domain>',
             '  <Grid Name="particles" GridType="Collection" CollectionType="Temporal">']

    def item(group: str, name: str, count: int, kind: str, precision: int, comps: int) -> str:
        dims = f"{count} {comps}" if comps > 1 else f"{count}"
        return (f'      <DataItem Dimensions="{dims}" NumberType="{kind}" Precision="{precision}" '
                f'Format="HDF">{h5name}:/{group}/{name}</DataItem>')

    with h5py.File(path, "r") as f:
        for key in sorted(f.get("snapshots", {})):
            g = f["snapshots"][key]
            group, count, index = f"snapshots/{key}", int(g.attrs["count"]), int(key)
            lines += [f'   <Grid Name="step{index}" GridType="Uniform">',
                      f'    <Time Value="{float(g.attrs["time"]):.17g}"/>',
                      f'    <Topology TopologyType="Polyvertex" NumberOfElements="{count}" '
                      'NodesPerElement="1"/>',
                      '    <Geometry GeometryType="XY">',
                      item(group, "position", count, "Float", 8, 2),
                      '    </Geometry>']
            for name, kind, precision, comps in _XDMF_ARRAYS:
                lines += [f'    <Attribute Name="{name}" AttributeType='
                          f'"{"Vector" if comps > 1 else "Scalar"}" Center="Node">',
                          item(group, name, count, kind, precision, comps),
                          '    </Attribute>']
            lines.append('   </Grid>')
    lines += ['  </Grid>', ' </Domain>', '</Xdmf>']
    return "\n".join(lines) + "\n"


def write_xdmf(path: str | Path) -> Path:
    """Writes xdmf_text(path) beside the result file (its name with .xdmf for
    its extension, as slidewave-run names it), through a temporary file and a
    rename; returns the XDMF file's path. For a result downloaded from a
    server (Client.download writes it) or renamed: the XDMF points into the
    HDF5 file by its name."""
    path = Path(path)
    out = path.with_suffix(".xdmf")
    tmp = out.with_name(out.name + ".tmp")
    try:
        tmp.write_text(xdmf_text(path))
        tmp.replace(out)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return out


def _plain(v):
    if isinstance(v, bytes):
        return v.decode()
    if isinstance(v, np.generic):
        return v.item()
    return v


def martin_moyce() -> np.ndarray:
    """The Martin & Moyce (1952) front data: rows of (T, Z)."""
    return np.loadtxt(_MARTIN_MOYCE, delimiter=",", comments=("#", "T"))


def koshizuka_oka_mps() -> np.ndarray:
    """Koshizuka & Oka's (1996) MPS computation of the same dam break: rows of
    (T, Z) (docs/validation.md)."""
    import csv

    with open(_KOSHIZUKA_OKA) as f:
        rows = [r for r in csv.reader(line for line in f if not line.startswith("#"))][1:]
    return np.array([(float(t), float(z)) for src, t, z in rows if src == "mps"])


def rest_since(t, e, share: float = 0.01) -> float:
    """Since when a kinetic-energy series `e` (at times `t`) has stayed below
    `share` of its peak: the first sample after the last one at or above it;
    NaN if that is the last sample (still moving at the end), t[0] if it never
    moved. The job summary's at_rest_since is the same rule, sample by sample
    (RestTracker, server/jobs/job_events.hpp)."""
    e = np.asarray(e, dtype=float)
    above = np.nonzero((e > 0) & (e >= share * np.max(e, initial=0.0)))[0]
    if len(above) == 0:
        return float(t[0])
    return float("nan") if above[-1] == len(e) - 1 else float(t[above[-1] + 1])


# The deposit's rule (solver/io/result_file.cpp, kDepositNeighbours): a
# particle counts with at least this many fluid particles of its material
# within 2h.
DEPOSIT_NEIGHBOURS = 3


def same_material_neighbours(pos: np.ndarray, material: np.ndarray, fluid: np.ndarray,
                             support: float) -> np.ndarray:
    """Per particle, the fluid particles of its material within `support`
    (r^2 < support^2, itself left out); 0 for particles that are not fluid.
    As the result file's deposit counts them, by cells of the support's size."""
    near = np.zeros(len(pos), dtype=np.int64)
    idx = np.flatnonzero(fluid)
    if len(idx) == 0 or not support > 0:
        return near
    s2 = support * support
    for rows, j in _cell_pairs(pos, idx, idx, support):
        i = idx[rows]
        dx = pos[i, 0] - pos[j, 0]
        dz = pos[i, 1] - pos[j, 1]
        ok = (dx * dx + dz * dz < s2) & (j != i) & (material[j] == material[i])
        near[idx] += np.bincount(rows[ok], minlength=len(idx))
    return near


def _cell_pairs(pos: np.ndarray, query: np.ndarray, candidates: np.ndarray, support: float):
    """Every pair of a query particle and a candidate (both index arrays into
    pos) in the same or a neighbouring cell of the support's size, once: yields
    (rows, j) per cell offset, rows into `query`, j into pos. The caller keeps
    the pairs within the support (a particle meets itself when it is in both)."""
    if len(query) == 0 or len(candidates) == 0:
        return
    lo = pos[np.concatenate([query, candidates])].min(axis=0)
    cq = np.floor((pos[query] - lo) / support).astype(np.int64) + 1
    cc = np.floor((pos[candidates] - lo) / support).astype(np.int64) + 1
    ny = int(max(cq[:, 1].max(), cc[:, 1].max())) + 2
    qkey = cq[:, 0] * ny + cq[:, 1]
    key = cc[:, 0] * ny + cc[:, 1]
    order = np.argsort(key, kind="stable")
    sorted_key = key[order]
    for off in (-ny - 1, -ny, -ny + 1, -1, 0, 1, ny - 1, ny, ny + 1):
        k = qkey + off
        first_slot = np.searchsorted(sorted_key, k, "left")
        count = np.searchsorted(sorted_key, k, "right") - first_slot
        rows = np.repeat(np.arange(len(query)), count)
        first = np.repeat(np.cumsum(count) - count, count)
        yield rows, candidates[order[np.repeat(first_slot, count) + np.arange(len(rows)) - first]]


def _volume_lines(r: Result) -> list[str]:
    """Whether the fluid fills the area its mass at its density says, at the
    last snapshot: per material, the median Shepard sum (Result.shepard) over
    its particles with at least 3/4 of a full kernel of neighbours,
    pi (2h/dx)^2 (21 at h = 1.5 dx), which leaves out the free surface and the box
    walls, where the sum is low for want of neighbours. 1.005 on the starting
    lattice; Pontesei at 60 s 0.999 / 0.995 with the stretch below the pressure
    floor recorded (the default), 0.864 with the clip (docs/physics.md)."""
    n = r.snapshot_count
    if n == 0 or "h" not in r.parameters or "dx" not in r.parameters:
        return []
    ratio = 2.0 * float(r.parameters["h"]) / float(r.parameters["dx"])
    # 3/4 of a full kernel, pi (2h/dx)^2 (as the solver's quarter kernel for
    # spray, Simulation): 21 at h = 1.5 dx.
    bulk = math.floor(0.75 * math.pi * ratio * ratio)
    sums, near = r._kernel_sums(n - 1)
    s = r.snapshot(n - 1)
    material = s.material[s.fluid]
    names = [x for x in str(r.parameters.get("materials", "")).split(",") if x]
    parts = []
    for k in np.unique(material):
        inner = (material == k) & (near >= bulk)
        if inner.sum() < 10:
            continue
        name = names[k] if k < len(names) else f"material {k}"
        parts.append(f"{float(np.median(sums[inner])):.3f} ({name}, {int(inner.sum())})")
    if not parts:
        return []
    return [f"  volume at t = {s.time:.4g} s: median Shepard sum in the bulk " + ", ".join(parts)
            + " (1: the fluid fills the area its mass at its density says; below 1: more)"]


def _body_potential_energy(r: Result) -> np.ndarray | None:
    """The rigid bodies' potential energy, summed, per sample: -M a . x with a
    the scenario's gravity plus body force, as the fluids' (J/m); None when the
    result does not give the bodies' masses."""
    mass = np.atleast_1d(np.asarray(r.parameters.get("body_mass", []), dtype=float))
    if r.bodies.shape[1] == 0 or mass.size != r.bodies.shape[1]:
        return None
    numerics = (r.scenario or {}).get("numerics") or {}
    g = numerics.get("gravity") or {"z": -9.81}
    f = numerics.get("body_force") or {}  # the recorded scenario keeps the proto's names
    a = np.array([g.get("x", 0.0) + f.get("x", 0.0), g.get("z", 0.0) + f.get("z", 0.0)])
    return -(mass[None, :] * (r.bodies[:, :, 0] * a[0] + r.bodies[:, :, 1] * a[1])).sum(axis=1)


def _summed_over_materials(r: Result, name: str) -> np.ndarray | None:
    """A per-material series of `r` summed over its materials, per sample;
    None where the file lacks it (NaN, or not there at all)."""
    e = np.asarray(getattr(r, name, np.full(len(r.time), np.nan)))
    e = e.reshape(len(r.time), -1).sum(axis=1)
    return None if np.isnan(e).any() else e


def _energy_lines(r: Result) -> list[str]:
    """The energy budget (docs/physics.md, "Energy"): the potential energy
    released from the first sample to the last, where it is at the end
    (kinetic, internal), what the bodies' contacts took (friction, impacts),
    what is gone (dissipated by the fluids, or carried out of the domain by
    removed particles), and the largest rise of the total between two
    samples, which a run without energy sources keeps near zero. With rigid
    bodies their kinetic and potential energy count too, and their contact
    work is taken out of the total; so is what densities set outside eq. (8)
    changed (`reset_energy`: the floor's clip, spray, lone particles), and
    what the removed particles took out (`removed_energy`) is counted back,
    where the file has them (since the thirteenth session of 2026-12-25):
    what is gone is then what the fluids dissipated. So is the work of the
    boundaries' pressure (`wall_work`, since the fourteenth session), which a
    wall or body particle's extrapolated pressure does. None for a
    file without the internal energy (written before 2026-12-25), or with
    bodies but without their contact work (before its twelfth session)."""
    ie = np.asarray(r.internal_energy)
    if len(r.time) < 2 or ie.size == 0 or np.isnan(ie).any():
        return []
    ke = np.asarray(r.kinetic_energy).reshape(len(r.time), -1).sum(axis=1)
    pe = np.asarray(r.potential_energy).reshape(len(r.time), -1).sum(axis=1)
    ie = ie.reshape(len(r.time), -1).sum(axis=1)
    work = np.zeros(len(r.time))
    if r.bodies.shape[1] > 0:
        body_pe = _body_potential_energy(r)
        w = np.asarray(r.body_contact_work)
        if body_pe is None or w.size == 0 or np.isnan(w).any():
            return []
        ke = ke + np.asarray(r.body_kinetic_energy).sum(axis=1)
        pe = pe + body_pe
        work = w.sum(axis=1)
    def count(name):  # a per-material count, summed, and whether the file has it
        e = _summed_over_materials(r, name)
        return (np.zeros(len(r.time)), False) if e is None else (e, True)
    reset, counted = count("reset_energy")
    walls, walls_counted = count("wall_work")
    # The removed particles: their kinetic and internal energy is carried out;
    # their potential energy where they left stays in the count of the
    # release (a particle thrown over a rim was lifted there by the flow).
    out = _summed_over_materials(r, "removed_energy")
    out_pe = _summed_over_materials(r, "removed_potential_energy")
    carried = out is not None and out_pe is not None
    if carried:
        pe = pe + out_pe
    else:
        out = np.zeros(len(r.time))
    total = ke + pe + ie - work - reset - walls + out
    n_out = int(r.removed[-1])
    removed = f"{n_out} particle" + ("" if n_out == 1 else "s")
    released = pe[0] - pe[-1]
    if not released > 0:
        return []  # nothing fell: a budget against a release says nothing
    gone = total[0] - total[-1]
    rise = max(0.0, float(np.max(np.diff(total))))
    # What came in: the release, and the kinetic energy at the start (a body
    # thrown in); the shares are of their sum.
    start = ke[0] if ke[0] > 1e-6 * released else 0.0
    put_in = released + start
    given = f" and {start:.4g} J/m of kinetic energy at the start" if start else ""
    contacts = (f"{-work[-1]:.4g} J/m ({-100 * work[-1] / put_in:.3g} %) taken by the bodies' "
                "contacts; " if r.bodies.shape[1] > 0 else "")
    def exchanged(e: float, by: str) -> str:
        return (f"{abs(e):.4g} J/m ({100 * abs(e) / put_in:.3g} %) "
                + ("taken out" if e < 0 else "put in") + f" by {by}; ")
    exchanges = (exchanged(reset[-1], "densities set outside eq. (8) (pressure floor, spray, "
                                      "lone particles)") if counted and reset[-1] != 0.0 else "")
    exchanges += (exchanged(walls[-1], "the boundaries' pressure (wall and body particles)")
                  if walls_counted and walls[-1] != 0.0 else "")
    return [f"  energy: {released:.4g} J/m of potential energy released{given}; at the end kinetic "
            f"{ke[-1]:.4g} and internal {ie[-1]:.4g} J/m ({ie[0]:.4g} at the start); "
            + contacts + exchanges
            + (f"{gone:.4g} J/m ({100 * gone / put_in:.3g} %) dissipated; "
               if carried and n_out == 0 and out[-1] == 0.0 else
               f"{out[-1]:.4g} J/m ({100 * out[-1] / put_in:.3g} %) carried out by the "
               f"{removed} removed; {gone:.4g} J/m "
               f"({100 * gone / put_in:.3g} %) dissipated; " if carried else
               f"{gone:.4g} J/m ({100 * gone / put_in:.3g} %) dissipated or carried out "
               f"({removed} removed); ")
            + ("the total never rose from one sample to the next" if rise == 0 else
               f"the total rose from one sample to the next by at most "
               f"{100 * rise / put_in:.2g} % of the " + ("energy put in" if start else "release"))]


def _rest_lines(r: Result, share: float = 0.01) -> list[str]:
    """Per material: its kinetic energy's peak, and since when it has stayed
    below `share` of it. A single sample below says little: the Pontesei
    deposit swings with the lake's seiche between 1 and 10 % of its peak
    (docs/validation.md), so the 60 s run's last sample, 1.1 %, was once
    read as "at rest"."""
    names = [m for m in str(r.parameters.get("materials", "")).split(",") if m]
    ke = np.asarray(r.kinetic_energy)
    t = np.asarray(r.time)
    if ke.ndim != 2 or len(t) < 2 or len(names) < 2:
        return []  # one material: the front and the energies say it
    out = []
    for k, name in enumerate(names[: ke.shape[1]]):
        e = ke[:, k]
        peak = float(np.max(e))
        if not peak > 0:
            continue
        i = int(np.argmax(e))
        since = rest_since(t, e, share)
        line = f"  kinetic energy of {name}: peak {peak:.3g} J/m at t = {t[i]:.4g} s; "
        if math.isnan(since):
            tail = t >= t[-1] - 0.1 * (t[-1] - t[0])
            line += (f"not at rest at the end ({100 * e[-1] / peak:.2g} % of the peak; "
                     f"up to {100 * e[tail].max() / peak:.2g} % in the last tenth of the run)")
        else:
            line += f"below {100 * share:g} % of it from t = {since:.4g} s to the end"
            if t[-1] - since < 0.1 * (t[-1] - t[0]):
                line += (" - only the run's last tenth: run it on (slidewave-run --extend) "
                         "to see whether it stays there")
        out.append(line)
    return out


def _deposit_lines(r: Result) -> list[str]:
    """Where the slide material ended: for a site case every material but the
    site's water, with its thickness over the ground; without a site every
    material that is not the first, with the top it reaches."""
    d = r.deposit
    if d is None or len(d.top) < 2:
        return []
    site = r.scenario.get("site")
    names = list(d.top)
    water = (site.get("water_material") or names[0]) if site is not None else names[0]
    ground = r.ground(d.x) if site is not None else None
    out = []
    for m in names:
        if m == water:
            continue
        ext = d.extent(m)
        if ext is None:
            out.append(f"  deposit of {m}: none left in the domain")
            continue
        line = f"  deposit of {m}: x = {ext[0]:.4g} to {ext[1]:.4g} m"
        if ground is not None:
            h = d.thickness(m, ground)
            if np.any(np.isfinite(h)):
                k = int(np.nanargmax(h))
                line += f", its top up to {h[k]:.3g} m above the ground (at x = {d.x[k]:.4g} m)"
        else:
            k = int(np.nanargmax(d.top[m]))
            line += f", its top up to z = {d.top[m][k]:.4g} m (at x = {d.x[k]:.4g} m)"
        out.append(line)
    return out


def envelope_lines(e: Envelope | None, hint: str = "slidewave envelope FILE --at X") -> list[str]:
    """The envelope's highest column and its wet stretch, with where to read
    it at any x (`hint`): a result's (`summary`) or a job's (`status`)."""
    if e is None:
        return []
    top = e.highest()
    what = f"the {e.material}" if e.material else "the fluid"
    if top is None:
        return [f"  envelope: {what} never reached any column"]
    wet = np.nonzero(np.isfinite(e.elevation))[0]
    return [f"  envelope: {what} reached {top[0]:.2f} m at most (x = {top[1]:.4g} m, "
            f"t = {top[2]:.4g} s), wet from x = {e.x[wet[0]] - 0.5 * e.dx:.4g} to "
            f"{e.x[wet[-1]] + 0.5 * e.dx:.4g} m ({hint})"]


def envelope_table(r: Result) -> tuple[list[str], np.ndarray]:
    """The envelope as a table: x, elevation, time, and with a site the
    ground before the event and the water's depth over it (elevation -
    ground); NaN where dry."""
    e = r.envelope
    if e is None:
        raise ValueError("no /envelope (a result written before 2026-12-24)")
    names, cols = ["x", "elevation", "time"], [e.x, e.elevation, e.time]
    ground = r.ground(e.x)
    if ground is not None:
        names += ["ground", "depth"]
        cols += [ground, e.elevation - ground]
    return names, np.column_stack(cols)


def _by_particles(particles: int, returns: int) -> str:
    """" (by N particles)" where the put-backs were fewer particles (one held
    at the guard's plane counts at every step); nothing when not recorded
    (results before 2026-12-24) or one return each."""
    if not particles or particles == returns:
        return ""
    return f" (by {particles} particle{'s' if particles != 1 else ''})"


def _summary(r: Result, a: float | None) -> str:
    out = [f"{r.path}: {r.summary.get('status', 'no summary (run unfinished)')}"]
    if r.summary:
        out.append(
            f"  {r.summary['steps']} steps, t = {r.summary['time']:.4g} s, "
            f"wall {r.summary['wall_seconds']:.1f} s, "
            f"{r.summary['fluid_particles']} fluid particles, {r.summary['removed']} removed"
            # absent from results written before 2026-12-21
            + (f", {r.summary['ground_returns']} put back from the ground"
               + _by_particles(r.summary.get("ground_returned_particles", 0),
                               r.summary["ground_returns"])
               if r.summary.get('ground_returns') else ""))
        if r.summary.get("stopped"):  # since 2026-12-24, eighth session
            out.append(f"  stopped at t = {r.summary['time']:.4g} s by "
                       f"{r.summary['stopped']}")
    out.append(f"  {len(r.time)} probe samples, {r.snapshot_count} snapshots")
    if r.build or r.continued_by_builds:
        out.append(f"  written by build {r.build or '(unrecorded: before 2026-12-23)'}"
                   + (f", run on by {', '.join(r.continued_by_builds)}"
                      if r.continued_by_builds else ""))
    if a:
        g = 9.81
        T = r.time * math.sqrt(2 * g / a)
        Z = r.front / a
        out.append("  surge front, Z = x/a against T = t sqrt(2g/a) (Martin & Moyce 1952; MPS:")
        out.append("  Koshizuka & Oka 1996's computation of the same column, docs/validation.md):")
        out.append("      T    Z(exp)   Z(SPH)   diff    Z(MPS)   diff")
        mps = koshizuka_oka_mps()
        for Tm, Zm in martin_moyce():
            if Tm > T[-1]:
                break
            z = float(np.interp(Tm, T, Z))
            line = f"  {Tm:6.3f}  {Zm:7.3f}  {z:7.3f}  {100 * (z - Zm) / Zm:+5.1f}%"
            if mps[0, 0] <= Tm <= mps[-1, 0]:
                zk = float(np.interp(Tm, mps[:, 0], mps[:, 1]))
                line += f"  {zk:7.3f}  {100 * (z - zk) / zk:+5.1f}%"
            out.append(line)
    elif math.isfinite(r.farthest_front()[0]):  # none for a site without a slide
        x, t = r.farthest_front()
        out.append(f"  front: farthest at x = {x:.4g} m at t = {t:.4g} s"
                   + (" (the slide runs towards -x)" if r.front_towards_negative else ""))
    banks = [b for b in str(r.parameters.get("runup_banks", "")).split(",") if b]
    tops, dx = bank_tops(r.scenario), float(r.parameters.get("dx", 0.0))
    # Per run-up probe, its still-water level (absent from files before it).
    still = np.atleast_1d(r.parameters.get("still_water_level", []))
    for k, name in enumerate(banks):
        col = r.runup[:, k]
        if np.all(np.isinf(col)):
            out.append(f"  run-up on {name}: the bank stayed dry")
        else:
            i = int(np.argmax(col))
            top = tops[k] if k < len(tops) else None
            reached = f" ({still[k] + col[i]:.2f} m)" if k < len(still) else ""
            out.append(f"  run-up on {name}: max {col[i]:.4g} m above still water{reached} "
                       f"at t = {r.time[i]:.4g} s"
                       + capped_text(col[i], top, dx))
    crests = _names(r, "crest_names", r.overtopping.shape[1], "crest")
    for k in range(r.overtopping.shape[1]):
        col = r.overtopping[:, k]
        i = int(np.argmax(col))  # past a probe line water can flow back
        most = (f"; at most {col[i]:.4g} m2/m at t = {r.time[i]:.4g} s"
                if col[i] > col[-1] else "")
        out.append(f"  overtopping past {crests[k]}: {col[-1]:.4g} m2/m at the end" + most)
    out.extend(envelope_lines(r.envelope))
    out.extend(_rest_lines(r))
    out.extend(_energy_lines(r))
    out.extend(_volume_lines(r))
    out.extend(_deposit_lines(r))
    body_names = [b for b in str(r.parameters.get("bodies", "")).split(",") if b]
    for k, name in enumerate(body_names[: r.bodies.shape[1]]):
        b = r.bodies[:, k, :]
        out.append(f"  body {name}: from ({b[0, 0]:.4g}, {b[0, 1]:.4g}) to ({b[-1, 0]:.4g}, {b[-1, 1]:.4g}) m, "
                   f"turned {np.degrees(b[-1, 2]):.1f} deg; fastest {np.hypot(b[:, 3], b[:, 4]).max():.3g} m/s")
    gx = r.parameters.get("gauge_x")
    if gx is not None and r.gauges.size:
        gx = np.atleast_1d(gx)
        gauges = _names(r, "gauge_names", len(gx), "gauge")
        for k, x in enumerate(gx):
            col = r.gauges[:, k]
            where = f"{gauges[k]} (gauge at x = {x:.4g} m)"
            if np.all(np.isnan(col)):
                out.append(f"  {where}: dry")
            else:
                i = int(np.nanargmax(col))
                out.append(f"  {where}: max elevation {col[i]:.4g} m at t = {r.time[i]:.4g} s")
    return "\n".join(out)


def series_table(r: Result) -> tuple[list[str], np.ndarray]:
    """The result's probe time series as one table: (column names, array of
    shape (samples, columns)). Columns: time_s, step, dt_s, front_m, then per
    gauge "gauge <name> m" (free-surface elevation; NaN where dry), per run-up
    probe "runup <name> m" (above its still water; -inf while the bank is
    dry), per crest "overtopping <name> m2/m", per material "kinetic_energy
    <name> J/m", then "potential_energy <name> J/m", "internal_energy <name>
    J/m", "reset_energy <name> J/m", "wall_work <name> J/m", "removed_energy
    <name> J/m" and "removed_potential_energy <name> J/m" per material (the
    energy budget; empty cells where a file written before 2026-12-25 has no
    internal energy, before its thirteenth session no reset or removed
    energy, before its fourteenth no wall work), per rigid body "body <name> x m",
    "z m", "angle rad" (from its start), "vx m/s", "vz m/s", "omega rad/s",
    "kinetic_energy J/m" and "contact_work J/m" (empty in older files), then
    removed (particles so far)."""
    cols = [("time_s", r.time), ("step", r.step), ("dt_s", r.dt), ("front_m", r.front)]
    gauges = _names(r, "gauge_names", r.gauges.shape[1] if r.gauges.ndim == 2 else 0, "gauge")
    cols += [(f"gauge {n} m", r.gauges[:, k]) for k, n in enumerate(gauges)]
    banks = [b for b in str(r.parameters.get("runup_banks", "")).split(",") if b]
    if len(banks) != r.runup.shape[1]:
        banks = [f"bank{k}" for k in range(r.runup.shape[1])]
    cols += [(f"runup {n} m", r.runup[:, k]) for k, n in enumerate(banks)]
    crests = _names(r, "crest_names", r.overtopping.shape[1], "crest")
    cols += [(f"overtopping {n} m2/m", r.overtopping[:, k]) for k, n in enumerate(crests)]
    ke = r.kinetic_energy if r.kinetic_energy.ndim == 2 else r.kinetic_energy[:, None]
    mats = [m for m in str(r.parameters.get("materials", "")).split(",") if m]
    if len(mats) != ke.shape[1]:
        mats = [f"material{k}" for k in range(ke.shape[1])]
    cols += [(f"kinetic_energy {n} J/m", ke[:, k]) for k, n in enumerate(mats)]
    reset = getattr(r, "reset_energy", np.full(ke.shape, np.nan))
    walls = getattr(r, "wall_work", np.full(ke.shape, np.nan))
    out = getattr(r, "removed_energy", np.full(ke.shape, np.nan))
    out_pe = getattr(r, "removed_potential_energy", np.full(ke.shape, np.nan))
    for name, e in (("potential_energy", r.potential_energy), ("internal_energy", r.internal_energy),
                    ("reset_energy", reset), ("wall_work", walls), ("removed_energy", out),
                    ("removed_potential_energy", out_pe)):
        e = e if e.ndim == 2 else e[:, None]
        cols += [(f"{name} {n} J/m", e[:, k]) for k, n in enumerate(mats)]
    bodies = _names(r, "bodies", r.bodies.shape[1], "body")
    for k, n in enumerate(bodies):
        cols += [(f"body {n} {label}", r.bodies[:, k, j]) for j, label in
                 enumerate(["x m", "z m", "angle rad", "vx m/s", "vz m/s", "omega rad/s"])]
        cols += [(f"body {n} kinetic_energy J/m", r.body_kinetic_energy[:, k]),
                 (f"body {n} contact_work J/m", r.body_contact_work[:, k])]
    cols.append(("removed", r.removed))
    return [n for n, _ in cols], np.column_stack([np.asarray(c, dtype=float) for _, c in cols])


def write_series_csv(r: Result, path: str | Path, table=None) -> Path:
    """series_table as CSV, for a spreadsheet: a header row, one row per probe
    sample, numbers in Python's shortest round-trip form (the file's doubles
    to the bit), step and removed as integers; NaN and infinities (a dry
    gauge or bank) as empty cells. `table`: another (names, rows) to write
    the same way (envelope_table)."""
    import csv

    names, table = table if table is not None else series_table(r)
    path = Path(path)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(names)
        counts = [k for k, n in enumerate(names) if n in ("step", "removed")]
        for row in table:
            cells = [repr(float(v)) if math.isfinite(v) else "" for v in row]
            for k in counts:
                cells[k] = str(int(row[k]))
            w.writerow(cells)
    return path


def _names(r, attribute: str, count: int, kind: str) -> list[str]:
    """Probe names from a parameters attribute; files written before names had none."""
    names = [n for n in str(r.parameters.get(attribute, "")).split(",") if n]
    return names if len(names) == count else [f"{kind}{k}" for k in range(count)]


def main(argv: list[str] | None = None, prog: str = "slidewave-results") -> int:
    ap = argparse.ArgumentParser(prog=prog, description="Summarise a slidewave result file.")
    ap.add_argument("file", help="result file (.h5) written by slidewave-run")
    ap.add_argument("--martin-moyce", metavar="A", type=float,
                    help="compare the surge front with Martin & Moyce (1952) and Koshizuka & "
                         "Oka's (1996) MPS computation for a column of width A (m)")
    args = ap.parse_args(argv)
    a = args.martin_moyce
    if a is not None and not (math.isfinite(a) and a > 0):
        print(f"{prog}: --martin-moyce {a:g}: the column width A must be a positive "
              "number (m)", file=sys.stderr)
        return 2
    try:
        with Result(args.file) as r:
            print(_summary(r, args.martin_moyce))
    except (OSError, KeyError, ValueError) as e:
        hint = ""
        if isinstance(e, OSError) and e.errno == errno.EAGAIN:
            hint = " - another program holds it (a run writing it?): read it when that has ended"
        print(f"{prog}: {args.file}: {e}{hint}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
