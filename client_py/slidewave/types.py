"""Plain-Python views of the service's messages: dataclasses and numpy arrays.

Every client call returns these, never protobuf messages.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

STATES = {0: "UNSPECIFIED", 1: "QUEUED", 2: "RUNNING", 3: "SUCCEEDED", 4: "FAILED", 5: "CANCELLED"}
TERMINAL_STATES = {"SUCCEEDED", "FAILED", "CANCELLED"}


@dataclass
class Envelope:
    """The highest the water's surface reached over the run (the file's
    /envelope, since 2026-12-24): per column of width dx from the domain's
    left end, the highest top (centre + dx/2) of a particle of the site's
    water (every fluid without a site) with at least two fluid neighbours
    within 2h, at any probe sample, and the time it was first reached; NaN
    where the water never was. A jet or a tongue counts (water was there), a
    droplet thrown clear does not. Taken at the probe samples: a crest that
    passes a column between two of them is read a little low."""

    x: np.ndarray          # column centres, m
    elevation: np.ndarray  # m a.s.l. (the case's z); NaN: dry all run
    time: np.ndarray       # s, when first reached
    dx: float
    material: str          # the material it follows ("": every fluid)
    since: float           # its first sample (> 0: resumed from a file without it)
    # The run's columns merged into one of these: 1, except in a job summary
    # of a stretch wetter than 10,000 columns (SurfaceEnvelope.merged).
    merged: int = 1

    def column(self, x: float) -> int | None:
        """The index of the column holding x, or None outside them."""
        k = int(math.floor((x - (self.x[0] - 0.5 * self.dx)) / self.dx)) if len(self.x) else -1
        return k if 0 <= k < len(self.x) else None

    def at(self, x: float) -> tuple[float, float]:
        """(elevation, time) at x: its column's; NaN outside the columns or dry."""
        k = self.column(x)
        return (math.nan, math.nan) if k is None else (float(self.elevation[k]),
                                                         float(self.time[k]))

    def highest(self) -> tuple[float, float, float] | None:
        """(elevation, x, time) of the highest column; None if all dry."""
        if not np.isfinite(self.elevation).any():
            return None
        k = int(np.nanargmax(self.elevation))
        return float(self.elevation[k]), float(self.x[k]), float(self.time[k])

    def highest_between(self, x1: float, x2: float) -> float:
        """The highest elevation (m a.s.l.) of the columns that overlap
        [x1, x2] (x1 = x2: the column holding x); NaN where all of them
        stayed dry or none lies there."""
        lo, hi = min(x1, x2), max(x1, x2)
        if lo == hi:
            return self.at(lo)[0]
        half = 0.5 * self.dx
        vals = self.elevation[(self.x + half > lo) & (self.x - half <= hi)]
        return float(np.nanmax(vals)) if np.isfinite(vals).any() else math.nan

    def padded(self, x_lo: float, x_hi: float) -> "Envelope":
        """The same columns, continued dry (NaN) on either side to cover
        [x_lo, x_hi]: a job summary's wet stretch drawn across its whole site."""
        if not len(self.x):
            return self
        left = max(0, int(math.ceil((self.x[0] - 0.5 * self.dx - x_lo) / self.dx - 1e-9)))
        right = max(0, int(math.ceil((x_hi - (self.x[-1] + 0.5 * self.dx)) / self.dx - 1e-9)))
        x = self.x[0] + self.dx * np.arange(-left, len(self.x) + right)
        pad = (np.full(left, np.nan), np.full(right, np.nan))
        return Envelope(x, np.concatenate([pad[0], self.elevation, pad[1]]),
                        np.concatenate([pad[0], self.time, pad[1]]), self.dx, self.material,
                        self.since, self.merged)

    @classmethod
    def from_pb(cls, e) -> "Envelope":
        """From a job summary's SurfaceEnvelope (its wet stretch)."""
        n = len(e.elevation)
        return cls(e.x_first + e.dx * np.arange(n), np.array(e.elevation, float),
                   np.array(e.time, float), e.dx, e.material, e.since, max(1, e.merged))

    def to_dict(self) -> dict:
        return {"x_first": float(self.x[0]) if len(self.x) else None, "dx": self.dx,
                "elevation": [_json_float(v) for v in self.elevation.tolist()],
                "time": [_json_float(v) for v in self.time.tolist()],
                "material": self.material, "since": self.since, "merged": self.merged}


@dataclass
class JobSummary:
    """What a finished (or running) job measured so far."""

    steps: int = 0
    simulated_time: float = 0.0
    wall_seconds: float = 0.0
    fluid_particles: int = 0
    removed_particles: int = 0
    max_front: float = math.nan
    max_front_time: float = math.nan
    max_gauge: np.ndarray = field(default_factory=lambda: np.zeros(0))
    snapshots: int = 0
    particle_steps_per_second: float = 0.0
    max_runup: np.ndarray = field(default_factory=lambda: np.zeros(0))       # per bank, m
    max_runup_time: np.ndarray = field(default_factory=lambda: np.zeros(0))  # per bank, s
    overtopping: np.ndarray = field(default_factory=lambda: np.zeros(0))     # per crest, m2/m
    ground_returns: int = 0  # fluid put back from the ground (terrain guard, docs/physics.md)
    # Per material: its largest kinetic energy (J/m) and since when it has
    # stayed below 1 % of that (s; NaN: it still moves at the end).
    peak_kinetic_energy: np.ndarray = field(default_factory=lambda: np.zeros(0))
    at_rest_since: np.ndarray = field(default_factory=lambda: np.zeros(0))
    materials: list[str] = field(default_factory=list)  # their names
    # The probes' names, in the order of max_runup, max_gauge and overtopping
    # (the scenario's probe names; "bank<i>", "gauge<i>", "crest<i>" if unnamed).
    runup_names: list[str] = field(default_factory=list)
    gauge_names: list[str] = field(default_factory=list)
    crest_names: list[str] = field(default_factory=list)
    # Per run-up probe, the still-water level it measures from (m a.s.l.):
    # max_runup + this is the elevation reached. Empty from servers before it.
    runup_still_water_level: np.ndarray = field(default_factory=lambda: np.zeros(0))
    # The build that ran it ("0.1.0+g<commit>"); "" from servers before 2026-12-23.
    build: str = ""
    # The front follows a slide running towards -x: max_front is then the
    # smallest x it reached (False from servers before 2026-12-23, third session).
    front_towards_negative: bool = False
    # How many particles ground_returns are (one held at the guard's plane
    # counts once per step in ground_returns); 0 from servers before 2026-12-24.
    ground_returned_particles: int = 0
    # The water's highest surface along the section over the run, its wet
    # stretch (a finished job's; None while it runs, for a result without one
    # and from servers older than the seventh session of 2026-12-24).
    envelope: Envelope | None = None
    # Why the run ended before its duration: a probe sample read above a limit
    # of the scenario's probes.stop_when (which, what, when; simulated_time is
    # when). "" for a run that went its whole duration, and from servers
    # before 2026-12-24 (eighth session).
    stopped: str = ""
    # Per crest, the most water that was past it at any sample (m2/m) and
    # when; equal to overtopping past a dam's crest, more past a probe line
    # the water flowed back over. Empty from servers before 2026-12-25.
    max_overtopping: np.ndarray = field(default_factory=lambda: np.zeros(0))
    max_overtopping_time: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def overtopping_ever(self) -> float:
        """The most water past the crests at any sample, summed over them
        (m2/m): > 0 once any water passed one. The end's overtopping from a
        server too old to say."""
        v = self.max_overtopping if len(self.max_overtopping) else self.overtopping
        return float(sum(v)) if len(v) else 0.0

    @classmethod
    def from_pb(cls, s) -> "JobSummary":
        return cls(s.steps, s.simulated_time, s.wall_seconds, s.fluid_particles,
                   s.removed_particles, s.max_front, s.max_front_time, np.array(s.max_gauge),
                   s.snapshots, s.particle_steps_per_second, np.array(s.max_runup),
                   np.array(s.max_runup_time), np.array(s.overtopping), s.ground_returns,
                   np.array(s.peak_kinetic_energy), np.array(s.at_rest_since),
                   list(s.materials), list(s.runup_names), list(s.gauge_names),
                   list(s.crest_names), np.array(s.runup_still_water_level), s.build,
                   s.front_towards_negative, s.ground_returned_particles,
                   Envelope.from_pb(s.envelope) if s.HasField("envelope") else None,
                   s.stopped, np.array(s.max_overtopping), np.array(s.max_overtopping_time))

    def to_dict(self) -> dict:
        d = dict(self.__dict__)
        for k, v in d.items():
            if isinstance(v, Envelope):
                d[k] = v.to_dict()
            elif isinstance(v, np.ndarray):
                d[k] = [_json_float(x) for x in v.tolist()]
            elif isinstance(v, float):
                d[k] = _json_float(v)
        return d


def _json_float(x: float):
    """JSON has no NaN or infinity: they become None."""
    return None if isinstance(x, float) and not math.isfinite(x) else x


@dataclass
class Job:
    id: str
    state: str                 # QUEUED, RUNNING, SUCCEEDED, FAILED, CANCELLED
    scenario_name: str = ""
    request_id: str = ""
    priority: int = 0
    labels: dict[str, str] = field(default_factory=dict)
    create_time: float = 0.0   # Unix s
    start_time: float = 0.0
    end_time: float = 0.0
    failure_reason: str = ""
    last_seq: int = 0
    summary: JobSummary = field(default_factory=JobSummary)
    continues: str = ""        # the job whose run this one continues (continue_job)
    # A RUNNING job's latest progress report (None before its first since the
    # server started, and once it has ended).
    progress: Progress | None = None
    # A RUNNING job's probe maxima so far (max_runup, max_runup_time,
    # max_gauge, overtopping, with the probes' names): None before its first
    # sample, once it has ended (its summary has them), and from servers
    # before 2026-12-23 (third session).
    so_far: JobSummary | None = None
    # Why the server holds the job back beyond its place in the queue: a
    # full data directory (QUEUED), or a stopped job whose end its store
    # cannot record yet (RUNNING); "" otherwise, and from servers before
    # 2026-12-24.
    waiting: str = ""
    # A QUEUED job: how many queued jobs (any client's) start before it (0:
    # it is next); 0 otherwise, and from servers before 2026-12-24.
    queue_position: int = 0

    @property
    def done(self) -> bool:
        return self.state in TERMINAL_STATES

    @classmethod
    def from_pb(cls, j) -> "Job":
        return cls(j.id, STATES.get(j.state, str(j.state)), j.scenario_name, j.request_id,
                   j.priority, dict(j.labels), j.create_time, j.start_time, j.end_time,
                   j.failure_reason, j.last_seq, JobSummary.from_pb(j.summary), j.continues,
                   Progress.from_pb(j.progress) if j.HasField("progress") else None,
                   JobSummary.from_pb(j.so_far) if j.HasField("so_far") else None,
                   j.waiting, j.queue_position)

    def to_dict(self) -> dict:
        d = {k: v for k, v in self.__dict__.items() if k not in ("summary", "progress", "so_far")}
        d["summary"] = self.summary.to_dict()
        d["progress"] = dict(self.progress.__dict__) if self.progress else None
        d["so_far"] = self.so_far.to_dict() if self.so_far else None
        return d


@dataclass
class StateChange:
    state: str
    reason: str = ""


@dataclass
class Progress:
    step: int
    simulated_time: float
    duration: float
    dt: float
    wall_seconds: float
    eta_seconds: float
    threads: int = 0  # OpenMP threads the job uses now (0: an older server)

    @property
    def fraction(self) -> float:
        return self.simulated_time / self.duration if self.duration > 0 else 0.0

    @classmethod
    def from_pb(cls, p) -> "Progress":
        return cls(p.step, p.simulated_time, p.duration, p.dt, p.wall_seconds, p.eta_seconds,
                   p.threads)


@dataclass
class Sample:
    time: float
    step: int
    front: float
    gauges: np.ndarray
    kinetic_energy: np.ndarray
    runup: np.ndarray       # per bank, m above still water; -inf while dry
    overtopping: np.ndarray  # per crest, m2/m
    # Per rigid body (Scenario.bodies order), columns x, z, angle, vx, vz,
    # omega, force_x, force_z, torque, kinetic_energy, contact_work (BODY_COLUMNS);
    # shape (bodies, 11).
    bodies: np.ndarray = field(default_factory=lambda: np.zeros((0, len(BODY_COLUMNS))))
    # The rest of the energy budget per material, J/m (ENERGY_FIELDS; the
    # result's series of the same names, docs/physics.md "Energy"): empty
    # from a server before 2026-12-25 (fourteenth session).
    potential_energy: np.ndarray = field(default_factory=lambda: np.zeros(0))
    internal_energy: np.ndarray = field(default_factory=lambda: np.zeros(0))
    reset_energy: np.ndarray = field(default_factory=lambda: np.zeros(0))
    wall_work: np.ndarray = field(default_factory=lambda: np.zeros(0))
    removed_energy: np.ndarray = field(default_factory=lambda: np.zeros(0))
    removed_potential_energy: np.ndarray = field(default_factory=lambda: np.zeros(0))


# Sample's per-material energies beside kinetic_energy, as SampleEvent names them.
ENERGY_FIELDS = ("potential_energy", "internal_energy", "reset_energy", "wall_work",
                 "removed_energy", "removed_potential_energy")


# contact_work: the work the body's contacts have done on it since the start,
# J/m (0 from a server before 2026-12-25, thirteenth session).
BODY_COLUMNS = ("x", "z", "angle", "vx", "vz", "omega", "force_x", "force_z", "torque",
                "kinetic_energy", "contact_work")


@dataclass
class SnapshotInfo:
    index: int
    time: float
    particles: int


@dataclass
class Event:
    """One entry of a job's event log. `kind` names which of state,
    progress, sample, snapshot or summary is set."""

    seq: int
    time: float  # Unix s when recorded
    kind: str
    state: StateChange | None = None
    progress: Progress | None = None
    sample: Sample | None = None
    snapshot: SnapshotInfo | None = None
    summary: JobSummary | None = None

    @classmethod
    def from_pb(cls, ev) -> "Event":
        kind = ev.WhichOneof("kind") or ""
        out = cls(ev.seq, ev.time, kind)
        if kind == "state":
            out.state = StateChange(STATES.get(ev.state.state, str(ev.state.state)), ev.state.reason)
        elif kind == "progress":
            out.progress = Progress.from_pb(ev.progress)
        elif kind == "sample":
            s = ev.sample
            out.sample = Sample(s.time, s.step, s.front, np.array(s.gauges),
                                np.array(s.kinetic_energy), np.array(s.runup),
                                np.array(s.overtopping),
                                np.array([[getattr(b, c) for c in BODY_COLUMNS] for b in s.bodies])
                                .reshape(len(s.bodies), len(BODY_COLUMNS)),
                                **{f: np.array(getattr(s, f)) for f in ENERGY_FIELDS})
        elif kind == "snapshot":
            out.snapshot = SnapshotInfo(ev.snapshot.index, ev.snapshot.time, ev.snapshot.particles)
        elif kind == "summary":
            out.summary = JobSummary.from_pb(ev.summary)
        return out


@dataclass
class Validation:
    valid: bool
    violations: list[tuple[str, str]]
    fluid_particles: int = 0
    estimated_steps: int = 0
    estimated_memory_bytes: int = 0


@dataclass
class ServerInfo:
    """The server itself (GetServerInfo): its build, where and how many jobs
    it runs, the limits a submission meets, its queue and data directory now,
    and whom it takes the caller for."""

    build: str = ""
    executor: str = ""  # "local" or "slurm"
    slots: int = 0
    cores: int = 0
    max_particles: float = 0.0
    max_duration: float = 0.0  # s simulated
    max_steps: float = 0.0
    max_result_bytes: float = 0.0
    max_queued_per_client: int = 0
    max_snapshots: int = 0
    queued: int = 0  # every client's
    running: int = 0
    data_free_bytes: int = 0
    waiting: str = ""  # why queued jobs are held back now (a full disk); "" if nothing holds them
    uptime_seconds: float = 0.0
    draining: bool = False
    principal: str = ""

    @classmethod
    def from_pb(cls, i) -> "ServerInfo":
        lim = i.limits
        return cls(i.build, i.executor, i.slots, i.cores, lim.max_particles, lim.max_duration,
                   lim.max_steps, lim.max_result_bytes, lim.max_queued_per_client,
                   lim.max_snapshots, i.queued, i.running, i.data_free_bytes, i.waiting,
                   i.uptime_seconds, i.draining, i.principal)

    def to_dict(self) -> dict:
        from dataclasses import asdict

        return asdict(self)


def _sampled(events, field: str) -> tuple[np.ndarray, list]:
    """The sample times of a job's events, and each sample's `field`."""
    samples = [ev.sample for ev in events if ev.sample is not None]
    return np.array([s.time for s in samples]), [getattr(s, field) for s in samples]


@dataclass
class RunupSeries:
    """Run-up time series of one job: time (T,) and runup (T, banks), m."""

    time: np.ndarray
    runup: np.ndarray

    @classmethod
    def from_events(cls, events) -> "RunupSeries":
        """From a job's events (their samples)."""
        t, ru = _sampled(events, "runup")
        return cls(t, np.array(ru).reshape(len(t), len(ru[0]) if ru else 0))


@dataclass
class BodySeries:
    """Rigid-body time series of one job: time (T,) and bodies (T, bodies, 11)
    with columns BODY_COLUMNS (x, z, angle, vx, vz, omega, force_x, force_z,
    torque, kinetic_energy, contact_work)."""

    time: np.ndarray
    bodies: np.ndarray

    @classmethod
    def from_events(cls, events) -> "BodySeries":
        """From a job's events (their samples)."""
        t, b = _sampled(events, "bodies")
        return cls(t, np.array(b).reshape(len(t), b[0].shape[0] if b else 0, len(BODY_COLUMNS)))


@dataclass
class EnergySeries:
    """The energy budget's time series of one job: time (T,) and, per name
    of "kinetic_energy" and ENERGY_FIELDS, an array (T, materials) in J/m,
    as the HDF5 result's series of that name (docs/physics.md, "Energy").
    From a server before 2026-12-25 (fourteenth session) the fields beyond
    kinetic_energy have no columns."""

    time: np.ndarray
    energies: dict

    @classmethod
    def from_events(cls, events) -> "EnergySeries":
        """From a job's events (their samples)."""
        samples = [ev.sample for ev in events if ev.sample is not None]
        out = {}
        for name in ("kinetic_energy",) + ENERGY_FIELDS:
            rows = [getattr(s, name) for s in samples]
            width = min((len(r) for r in rows), default=0)
            out[name] = np.array([r[:width] for r in rows]).reshape(len(rows), width)
        return cls(np.array([s.time for s in samples]), out)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.energies[name]


def snapshots_in(events) -> int:
    """How many snapshots a job's events announce (indices from 0)."""
    return 1 + max((ev.snapshot.index for ev in events if ev.snapshot is not None), default=-1)
