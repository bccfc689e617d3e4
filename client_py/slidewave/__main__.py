"""The slidewave command line.

  slidewave submit CASE.json [--set path=value ...] [--watch]   queue a scenario
  slidewave submit CASE.json --set numerics.duration=90 --continue JOB   run a job on
  slidewave continue JOB [--duration 90]                       the same, the case from the server
                                                               (a CANCELLED job: to its end)
  slidewave scenario JOB [--out CASE.json]                     the scenario a job runs
  slidewave validate CASE.json [--set ...]                     check it without running
  slidewave ground CASE.json SURVEY.csv [--bank NAME=X0:X1] [--out NEW.json]
                                                               the case on a surveyed profile
  slidewave ground CASE.json [SURVEY.csv] --failure-surface F.csv   the slide cut out along F
  slidewave preview CASE.json [--out FILE.png]                 the site drawn as given
  slidewave watch JOB | status JOB | list | cancel JOB | delete JOB
  slidewave cancel --label sweep=NAME | delete --label sweep=NAME   a whole sweep or search
  slidewave info [--wait 30]                                   the server, its queue and limits
  slidewave download JOB [--out FILE]                          the HDF5 result, checksum verified,
                                                               and its XDMF for ParaView
  slidewave plot JOB [--out DIR]                               run-up curve and snapshots as PNG
  slidewave render JOB --out frames/ [--colour material|speed] snapshots as PNG frames
  slidewave sweep CASE.json --vary water_level=780:800:5 --vary slide.volume=2e6,3e6
  slidewave safe-level CASE.json --between 740:800 --max-elevation 880   highest safe filling
  slidewave safe-level ... --confirm-dx 1                      and the answer run again finer
  slidewave safe-level ... --vary slide.volume=1e6,2e6,3e6     the safe level for each volume
  slidewave run CASE.json [--download FILE]                    submit, follow, summarise
  slidewave summary RESULT.h5                                  summarise a result file
  slidewave xdmf RESULT.h5                                     its XDMF for ParaView (after a rename)
  slidewave series RESULT.h5 [--out FILE.csv]                  its probe time series as CSV
  slidewave envelope RESULT.h5|JOB [B.h5 ...] [--at X] [--plot F.png]  the highest water at any x
  slidewave report RESULT.h5|JOB --out DIR                     the run as a record for the file
  slidewave impulse --speed 58 --thickness 12 --volume 2.2e5 --width 100 --depth 80 --angle 40 --density 1700
                                                               Heller & Hager's empirical wave (no server)

Every command takes --json for machine-readable output. Exit codes: 0 done
(a job SUCCEEDED), 1 a job FAILED or was CANCELLED, 2 invalid input (case
file, scenario, server limit), 3 server unavailable or other server error,
4 authentication, 5 no such job, 6 conflict, 7 checksum mismatch, 8 safe-level
--confirm-dx found the answer unsafe at the finer spacing, 130
interrupted, 141 stdout closed by its reader (`| head`). The server address comes from --server or $SLIDEWAVE_SERVER
(default 127.0.0.1:50051), a token from --token or $SLIDEWAVE_TOKEN.
"""

from __future__ import annotations

import argparse
import csv
import itertools
import json
import math
import os
import re
import sys
import threading
import time
import uuid
from pathlib import Path

EXIT_OK, EXIT_JOB_FAILED, EXIT_INPUT = 0, 1, 2
EXIT_UNCONFIRMED = 8  # safe-level --confirm-dx: the answer is unsafe at the finer spacing
EXIT_PIPE = 141  # stdout closed by its reader: the shell's code for SIGPIPE

# Short names for --vary and --set in reservoir scenarios.
ALIASES = {
    "water_level": "site.water_level",
    "slide.volume": "landslides[0].layer.volume",
    "slide.width": "landslides[0].layer.width",
    "slide.z_bottom": "landslides[0].layer.z_bottom",
    "slide.z_top": "landslides[0].layer.z_top",
    "dx": "numerics.dx",
    "duration": "numerics.duration",
}


def _path(p: str) -> str:
    return ALIASES.get(p, p)


class Bar:
    """A progress bar on stderr (tqdm when installed), silent when stderr is
    not a terminal and `force` is off."""

    def __init__(self, total: float, desc: str, enabled: bool = True):
        self.enabled = enabled
        self.total = total
        self.n = 0.0
        self._tqdm = None
        if enabled:
            try:
                from tqdm import tqdm

                self._tqdm = tqdm(total=total, desc=desc, unit="s", file=sys.stderr,
                                  bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.4g}/{total:.4g} s "
                                             "[{elapsed}<{remaining}{postfix}]")
            except ImportError:
                self.desc = desc
        self.extra = ""

    def note(self, text: str) -> None:
        """A note after the bar (the run-up so far), shown from the next update."""
        if self._tqdm is not None:
            self._tqdm.set_postfix_str(text, refresh=False)
        self.extra = text

    def update_to(self, n: float) -> None:
        if not self.enabled:
            return
        n = min(max(n, 0.0), self.total)
        if self._tqdm is not None:
            self._tqdm.update(n - self.n)
        else:
            print(f"\r{self.desc}: {100 * n / self.total if self.total else 100:5.1f} %"
                  + (f", {self.extra}" if self.extra else ""), end="", file=sys.stderr, flush=True)
        self.n = n

    def say(self, text: str) -> None:
        """A line on stderr above the bar (or on its own without one)."""
        if self._tqdm is not None:
            self._tqdm.write(text, file=sys.stderr)
        else:
            print(("\n" if self.enabled and self.n else "") + text, file=sys.stderr, flush=True)

    def close(self) -> None:
        if not self.enabled:
            return
        if self._tqdm is not None:
            self._tqdm.close()
        else:
            print(file=sys.stderr)


def _client(args):
    from slidewave.client import Client

    c = Client(args.server, token=args.token or os.environ.get("SLIDEWAVE_TOKEN"), tls=args.tls)
    # Once reached, the server going away (a restart) is ridden out and said
    # on stderr; a server never reached is an error at once (exit 3).
    c.on_reconnect = _reconnecting()
    return c


def _out(args, obj, text: str) -> None:
    print(json.dumps(obj, indent=2) if args.json else text, flush=True)


def _say_on_stderr(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def _named(names: list, k: int, kind: str) -> str:
    """A probe's name from the summary; a server before probe names gave none."""
    return names[k] if k < len(names) else f"{kind}{k}"


def _probe_lines(s, tops: list, dx: float, prefix: str = "") -> list[str]:
    """The probe maxima of a job summary (or of a running job's so_far) as
    `status` prints them: each run-up (capped at the top of its bank where it
    got there), each crest's overtopping, each gauge's highest surface."""
    from slidewave.safety import capped_text

    lines = []
    for k, (ru, t) in enumerate(zip(s.max_runup, s.max_runup_time)):
        still = (f" ({s.runup_still_water_level[k] + ru:.2f} m)"
                 if k < len(s.runup_still_water_level) else "")
        top = tops[k] if k < len(tops) else None
        lines.append(f"  {prefix}run-up on {_named(s.runup_names, k, 'bank')}: " + (
            "dry" if math.isinf(ru) else
            f"max {ru:.4f} m above still water{still} at t = {t:.4f} s"
            + capped_text(ru, top, dx)))
    most = s.max_overtopping
    for k, o in enumerate(s.overtopping):
        # Past a probe line the water can flow back: the most it ever was too.
        ever = (f", at most {most[k]:.4g} m2/m at t = {s.max_overtopping_time[k]:.4g} s"
                if k < len(most) and most[k] > o else "")
        lines.append(f"  {prefix}overtopping past {_named(s.crest_names, k, 'crest')}: {o:.4g} m2/m"
                     + ever)
    for k, g in enumerate(s.max_gauge):
        lines.append(f"  {prefix}{_named(s.gauge_names, k, 'gauge')} (gauge): "
                     + ("dry" if math.isnan(g) else f"max elevation {g:.4f} m"))
    return lines


def _place_text(n: int) -> str:
    """A queued job's place (Job.queue_position), in words."""
    return ("next to start" if n == 0 else "1 job starts before it" if n == 1 else
            f"{n} jobs start before it")


def _job_text(job, scenario: dict | None = None) -> str:
    """The job as `status` prints it; with its scenario, a run-up that reached
    the top of its bank says so (safety.over_the_top)."""
    from slidewave.results import envelope_lines
    from slidewave.safety import bank_tops

    tops = bank_tops(scenario) if scenario else []
    dx = float(scenario.get("numerics", {}).get("dx", 0.0)) if scenario else 0.0
    s = job.summary
    lines = [f"job {job.id} ({job.scenario_name}): {job.state}"
             + (f" - {job.failure_reason}" if job.failure_reason else "")
             + (f" (continues job {job.continues})" if job.continues else "")]
    if job.state == "QUEUED":
        lines.append(f"  queued: {_place_text(job.queue_position)}")
    if job.waiting:
        lines.append(f"  waiting: {job.waiting}")
    p = job.progress
    if p is not None:
        lines.append(f"  t = {p.simulated_time:.4g} of {p.duration:.4g} s ({100 * p.fraction:.0f} %), "
                     f"step {p.step}, dt {p.dt:.3g} s, wall {p.wall_seconds:.1f} s, "
                     f"about {p.eta_seconds:.0f} s to go, {p.threads} threads")
    so = job.so_far if job.state == "RUNNING" else None
    if so is not None:  # the maxima so far of a running job (Job.so_far)
        lines += _probe_lines(so, tops, dx, "so far, ")
        lines += [f"  so far, {line[2:]}" for line in
                  envelope_lines(so.envelope, "slidewave envelope JOB reads it")]
    if s.steps or s.stopped:  # (a stop limit passed at the first sample: 0 steps)
        lines.append(f"  {s.steps} steps, t = {s.simulated_time:.4g} s, wall {s.wall_seconds:.1f} s, "
                     f"{s.fluid_particles} fluid particles ({s.particle_steps_per_second:.3g} "
                     f"particle-steps/s)" + (f", build {s.build}" if s.build else ""))
        if s.stopped:
            duration = scenario.get("numerics", {}).get("duration") if scenario else None
            of = f" of {float(duration):.4g} s" if duration else ""
            lines.append(f"  stopped at t = {s.simulated_time:.4g} s{of} by "
                         f"{s.stopped}")
        if math.isfinite(s.max_front):  # none for a site without a slide
            lines.append(f"  front: farthest at x = {s.max_front:.4f} m at t = "
                         f"{s.max_front_time:.4f} s"
                         + (" (the slide runs towards -x)" if s.front_towards_negative else ""))
        lines += _probe_lines(s, tops, dx)
        lines += envelope_lines(s.envelope, "safe-level --water-below X=Z judges by it")
        for k, (peak, since) in enumerate(zip(s.peak_kinetic_energy, s.at_rest_since)):
            name = s.materials[k] if k < len(s.materials) else f"material {k}"
            lines.append(f"  {name}: kinetic energy peak {peak:.3g} J/m; " + (
                "not at rest at the end" if math.isnan(since) else
                f"below 1 % of it from t = {since:.4g} s"))
    return "\n".join(lines)


def _event_text(ev) -> str:
    if ev.kind == "state":
        return f"[{ev.seq:5d}] state {ev.state.state}" + (f" ({ev.state.reason})" if ev.state.reason else "")
    if ev.kind == "progress":
        p = ev.progress
        return (f"[{ev.seq:5d}] t = {p.simulated_time:.4f} / {p.duration:.4f} s ({100 * p.fraction:5.1f} %)"
                f"  step {p.step}  wall {p.wall_seconds:.1f} s  eta {p.eta_seconds:.0f} s")
    if ev.kind == "sample":
        s = ev.sample
        g = " ".join("dry" if math.isnan(x) else f"{x:.4f}" for x in s.gauges)
        ru = " ".join("dry" if math.isinf(x) else f"{x:.4f}" for x in s.runup)
        front = f"  front {s.front:.4f} m" if math.isfinite(s.front) else ""
        return (f"[{ev.seq:5d}] t = {s.time:.4f} s{front}  gauges {g}"
                + (f"  run-up {ru} m" if len(s.runup) else ""))
    if ev.kind == "snapshot":
        return f"[{ev.seq:5d}] snapshot {ev.snapshot.index} at t = {ev.snapshot.time:.4f} s"
    if ev.kind == "summary":
        return f"[{ev.seq:5d}] summary: {ev.summary.steps} steps, wall {ev.summary.wall_seconds:.1f} s"
    return f"[{ev.seq:5d}] {ev.kind}"


def _event_dict(ev) -> dict:
    from dataclasses import asdict

    import numpy as np

    def finite(x):  # JSON has no NaN or infinity: null; nested for a 2-D array (bodies)
        if isinstance(x, list):
            return [finite(y) for y in x]
        return x if math.isfinite(x) else None

    d = {"seq": ev.seq, "time": ev.time, "kind": ev.kind}
    part = getattr(ev, ev.kind, None) if ev.kind else None
    if part is not None:
        body = part.to_dict() if hasattr(part, "to_dict") else asdict(part)
        d[ev.kind] = {k: (finite(v.tolist()) if isinstance(v, np.ndarray)
                          else finite(v) if isinstance(v, float) else v)
                      for k, v in body.items()}
    return d


def _reconnecting(say=None):
    """watch()'s on_reconnect for the command line: a line on stderr when
    the server goes away and one a minute while it stays away; one for all
    the runs a sweep follows when they lose it together."""
    said = [-math.inf]

    def note(why: str, away: float) -> None:
        from slidewave.client import RECONNECT_FOR

        now = time.monotonic()
        if now - said[0] < (10.0 if away == 0.0 else 60.0):
            return
        said[0] = now
        text = (f"slidewave: lost the server ({why}); reconnecting, for up to "
                f"{RECONNECT_FOR:.0f} s" if away == 0.0 else
                f"slidewave: the server is still away after {away:.0f} s; reconnecting")
        (say or _say_on_stderr)(text)

    return note


# How often a followed job is asked why it waits (_say_waiting), how often
# the same reason is said again while it stays, and how often at most a
# queued job's new place in the queue is said.
WAITING_POLL = 5.0
WAITING_REPEAT = 600.0
PLACE_EVERY = 60.0


class _Poller:
    """Calls `poll()` every `every` s (the first time `every` s after the
    start) in a daemon thread until stopped: by calling it, or at the end of
    a `with` block. A poll that fails (the server away) is skipped: the
    followers say when the server is away."""

    def __init__(self, every: float, poll, name: str):
        self._stop = threading.Event()

        def run() -> None:
            while not self._stop.wait(every):
                try:
                    poll(self._stop.is_set)
                except Exception:  # noqa: BLE001 - the next poll tries again
                    continue

        threading.Thread(target=run, name=name, daemon=True).start()

    def __call__(self) -> None:
        self._stop.set()

    def __enter__(self) -> "_Poller":
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()


def _reason_key(why: str) -> str:
    """A waiting reason less its numbers (seconds, bytes, how long): the
    same reason with other numbers in it is not news."""
    import re

    return re.sub(r"[0-9][0-9.]*", "#", re.sub(r"\(for [^)]*\)", "", why))


def _say_waiting(c, job_id: str, say, every: float = WAITING_POLL) -> _Poller:
    """While a job is followed, asks for it every `every` s (a job that starts
    at once says nothing) and says why the server holds it back (Job.waiting:
    a full data directory, a Slurm batch job that Slurm has not started) when
    that changes, and again every WAITING_REPEAT s while it stays; and a
    queued job's place in the queue, then its new place at most every
    PLACE_EVERY s: the job's event stream is silent meanwhile."""
    said, said_at, place, place_at = "", -math.inf, None, -math.inf

    def poll(stopped) -> None:
        nonlocal said, said_at, place, place_at
        job = c.get(job_id, retry=False)
        why, key, now = job.waiting, _reason_key(job.waiting), time.monotonic()
        if stopped():
            return
        if why and (key != said or now - said_at >= WAITING_REPEAT):
            say(f"slidewave: job {job_id} waits: {why}")
            said_at = now
        said = key
        if job.state != "QUEUED" or why:
            place = None
        elif job.queue_position != place and (place is None or now - place_at >= PLACE_EVERY):
            say(f"slidewave: job {job_id} is queued: {_place_text(job.queue_position)}")
            place, place_at = job.queue_position, now

    return _Poller(every, poll, "slidewave-waiting")


def _say_runs_waiting(c, label: str, say, every: float = 2 * WAITING_POLL) -> _Poller:
    """_say_waiting for the runs of a sweep or search (the jobs with `label`,
    one ListJobs call every `every` s): why they are held back, each reason
    with how many runs it holds, when that changes and every WAITING_REPEAT s
    while it stays."""
    said, said_at = None, -math.inf

    def poll(stopped) -> None:
        nonlocal said, said_at
        reasons: dict[str, list[str]] = {}
        for j in c.list(label=label, retry=False):
            if j.waiting and j.state in ("QUEUED", "RUNNING"):
                reasons.setdefault(_reason_key(j.waiting), []).append(j.waiting)
        keys, now = sorted(reasons), time.monotonic()
        if stopped():
            return
        if keys and (keys != said or now - said_at >= WAITING_REPEAT):
            for k in keys:
                n = len(reasons[k])
                say(f"slidewave: {n} run{'s wait' if n > 1 else ' waits'}: {reasons[k][0]}")
            said_at = now
        said = keys

    return _Poller(every, poll, "slidewave-runs-waiting")


def _follow(c, job_id: str, args, show_events: bool = False) -> object:
    """Follows a job with a progress bar (simulated time over total; after
    it the highest run-up so far on the first bank, from the samples) and
    returns the final Job. Why the job waits, while it does, goes to stderr."""
    bar, runup = None, -math.inf

    def say(text: str) -> None:
        (bar.say if bar is not None else _say_on_stderr)(text)

    with _say_waiting(c, job_id, say):
        for ev in c.watch(job_id, on_reconnect=_reconnecting(say)):
            if args.json and show_events:
                print(json.dumps(_event_dict(ev)), flush=True)
            elif show_events and (ev.kind != "progress"):
                print(_event_text(ev), flush=True)
            if ev.kind == "progress":
                if bar is None:
                    bar = Bar(ev.progress.duration, f"job {job_id[:8]}",
                              enabled=not args.no_progress)
                    if math.isfinite(runup):
                        bar.note(f"run-up so far {runup:.2f} m")
                bar.update_to(ev.progress.simulated_time)
            elif ev.kind == "sample" and len(ev.sample.runup) and ev.sample.runup[0] > runup:
                runup = float(ev.sample.runup[0])
                if bar is not None and math.isfinite(runup):
                    bar.note(f"run-up so far {runup:.2f} m")
            elif ev.kind == "state" and ev.state.state in ("SUCCEEDED",) and bar is not None:
                bar.update_to(bar.total)
            elif (ev.kind == "state" and ev.state.state == "QUEUED" and ev.state.reason
                  and bar is not None and not show_events):
                # Back in the queue after it ran (a full disk, a server stopping):
                # why, since its progress starts again from its last checkpoint.
                bar.say(f"job {job_id}: back in the queue: {ev.state.reason}")
    if bar is not None:
        bar.close()
    return c.get(job_id)


def _exit_for(job) -> int:
    return EXIT_OK if job.state == "SUCCEEDED" else EXIT_JOB_FAILED


def _load_case(args):
    """The case file with its --set settings (and --section files) applied."""
    from slidewave.scenario import apply_settings, load

    sc = load(args.case)
    settings = [f"{_path(s.partition('=')[0])}={s.partition('=')[2]}" for s in (args.set or [])]
    return apply_settings(sc, settings, getattr(args, "section", None) or [])


# Commands.
def cmd_submit(args) -> int:
    c = _client(args)
    sc = _load_case(args)
    labels = dict(kv.split("=", 1) for kv in (args.label or []))
    job = c.submit(sc, request_id=args.request_id, labels=labels, priority=args.priority,
                   continue_job=args.continue_job or "")
    return _submitted(c, job, args, f"submitted {args.case} as job {job.id}")


def _submitted(c, job, args, said: str) -> int:
    """Says that `job` was queued; with --watch follows it to its end."""
    if job.waiting and not args.json:
        print(f"slidewave: job {job.id} waits: {job.waiting}", file=sys.stderr)
    if not args.watch:
        _out(args, job.to_dict(), said)
        return EXIT_OK
    if not args.json:
        print(said, flush=True)
    _follow(c, job.id, args, show_events=args.events)
    job, sc = c.with_scenario(job.id)
    _out(args, job.to_dict(), _job_text(job, sc))
    return _exit_for(job)


def cmd_continue(args) -> int:
    c = _client(args)
    if args.duration is None:
        job = c.get(args.job)
        if job.state == "SUCCEEDED" and not job.summary.stopped:
            print(f"slidewave: --duration: job {args.job} ran to its end (t = "
                  f"{job.summary.simulated_time:.6g} s); give a longer duration to run it on",
                  file=sys.stderr)
            return EXIT_INPUT
    elif not (math.isfinite(args.duration) and args.duration > 0):
        print(f"slidewave: --duration: is {args.duration}, must be a positive number of seconds",
              file=sys.stderr)
        return EXIT_INPUT
    from slidewave.errors import Conflict

    labels = dict(kv.split("=", 1) for kv in (args.label or []))
    try:
        job = c.run_on(args.job, duration=args.duration, request_id=args.request_id,
                       labels=labels, priority=args.priority)
        said = f"job {job.id} continues job {args.job}"
    except Conflict as e:
        # Cancelled while queued: nothing to run on from, so from the start.
        was, sc = c.with_scenario(args.job)
        if "no checkpoint" not in e.message or was.state != "CANCELLED":
            raise
        if args.duration is not None:
            sc.setdefault("numerics", {})["duration"] = float(args.duration)
        rid = f"{args.request_id[:57]}-again" if args.request_id else None  # as in a sweep
        job = c.submit(sc, request_id=rid, labels={**was.labels, **labels},
                       priority=args.priority)
        said = f"job {args.job} was cancelled before it ran; job {job.id} runs it from the start"
    return _submitted(c, job, args, said)


def cmd_scenario(args) -> int:
    sc = _client(args).scenario(args.job)
    if args.out:
        from slidewave.scenario import save

        save(sc, args.out)
        _out(args, {"job": args.job, "path": str(args.out)},
             f"wrote the scenario of job {args.job} to {args.out}")
    else:
        print(json.dumps(sc, indent=2), flush=True)
    return EXIT_OK


def cmd_ground(args) -> int:
    """The case on a surveyed ground profile (a CSV of x, z), its banks
    carried over by their x ranges or given with --bank; with
    --failure-surface its slide cut out of the ground along that surface."""
    from slidewave.scenario import (MAX_GROUND_POINTS, cut_slide, ground_points, load,
                                    read_profile, save, simplify_profile, with_ground)

    banks = {}
    for spec in args.bank or []:
        name, sep, rng = spec.partition("=")
        lo, sep2, hi = rng.partition(":")
        try:
            if not (name and sep and sep2):
                raise ValueError
            banks[name] = (float(lo), float(hi))
        except ValueError:
            raise ValueError(f"--bank {spec}: expected NAME=X_FROM:X_TO (m), "
                             "e.g. slide_bank=0:300") from None
    if not (args.survey or args.failure_surface):
        raise ValueError("give a survey, a --failure-surface, or both")
    for given, what in ((args.survey, "the survey"), (args.failure_surface, "the failure surface")):
        if args.out and given and Path(args.out).resolve() == Path(given).resolve():
            raise ValueError(f"--out {args.out}: is {what} itself")
    _require_suffix("--out", args.out, ".json", "a case file")  # not a survey.csv replaced
    if args.simplify is not None and not (math.isfinite(args.simplify) and args.simplify > 0):
        raise ValueError(f"--simplify {args.simplify:g}: must be a positive length (m)")
    base = load(args.case)
    if args.survey:
        points = read_profile(args.survey)
        source = f"the {len(points)} points of {args.survey}"
    else:
        points = ground_points(base)
        source = "its own ground"
    read, lines = len(points), []
    if args.survey and points[-1][0] < points[0][0]:
        # A survey taken from the right bank: the ground runs left to right
        # (the fluid on the left of its direction), the same points reversed.
        points.reverse()
        lines.append(f"the survey runs right to left (x from {points[-1][0]:g} to "
                     f"{points[0][0]:g} m): its points taken in reverse order")
    if args.simplify is not None:
        points = simplify_profile(points, args.simplify)
        lines.append(f"simplified: {len(points)} of the {read} points, each dropped within "
                     f"{args.simplify:g} m of the profile kept")
    slides = base.get("landslides", [])
    if args.failure_surface:
        if not 0 <= args.slide < len(slides):
            raise ValueError(f"--slide {args.slide}: the case has {len(slides)} landslides; the "
                             "slide cut out keeps that landslide's material")
        surface = read_profile(args.failure_surface, least=2, what="a failure surface")
        points, polygon, cut = cut_slide(points, surface)
        width = (slides[args.slide].get("layer") or {}).get("width")
        volume = f" ({cut['area'] * width:.4g} m3 over its layer's width of {width:g} m)" \
            if width else ""
        lines.append(f"slide {args.slide}: cut out along {args.failure_surface} from x = "
                     f"{cut['x'][0]:g} to {cut['x'][1]:g} m, {cut['area']:.6g} m2 in section"
                     + volume)
        for end, dz in zip(("left", "right"), cut["moved"]):
            if dz != 0.0:
                lines.append(f"  the surface's {end} end moved onto the ground by {dz:+.3g} m")
    if len(points) > MAX_GROUND_POINTS:
        raise ValueError(f"{args.survey or args.case}: {len(points)} points"
                         + (f" (after --simplify {args.simplify:g})" if args.simplify else "")
                         + f", the server takes at most {MAX_GROUND_POINTS}: --simplify TOL "
                         "keeps the profile within TOL m with fewer (a quarter of numerics.dx "
                         "loses nothing the run resolves)")
    case, found = with_ground(base, points, banks)
    if args.failure_surface:
        slide = case["landslides"][args.slide]
        slide.pop("layer", None)
        slide["polygon"] = {"vertices": [{"x": x, "z": z} for x, z in polygon]}
    lines += [f"{name}: points {i}-{j} (x {points[i][0]:g} to {points[j][0]:g} m, "
              f"z {points[i][1]:g} to {points[j][1]:g} m)" for name, (i, j) in found.items()]
    if not args.out:
        print(json.dumps(case, indent=2), flush=True)
        for line in lines:
            _say_on_stderr(line)
        return EXIT_OK
    save(case, args.out)
    _out(args, {"path": str(args.out), "points": len(points),
                "banks": {n: {"first_point": i, "last_point": j} for n, (i, j) in found.items()},
                **({"slide_area": cut["area"]} if args.failure_surface else {})},
         "\n".join([f"wrote {args.out}: {args.case} on {source}"]
                   + lines + [f"check it: slidewave validate {args.out}"]))
    return EXIT_OK


def cmd_preview(args) -> int:
    """The case's site as given, drawn before anything runs (no server)."""
    from slidewave import plots

    case = _load_case(args)
    out = Path(args.out) if args.out else Path(Path(args.case).stem + ".png")
    _require_suffix("--out", out, ".png")
    plots.site_figure(case, out)
    _out(args, {"path": str(out)}, f"{out}: {args.case} as given (the ground, the filling level, "
         "the slides, the bodies, the probes)")
    return EXIT_OK


def cmd_validate(args) -> int:
    c = _client(args)
    v = c.validate(_load_case(args))
    text = ("valid: " + f"{v.fluid_particles} fluid particles, at least {v.estimated_steps} steps, "
            f"{v.estimated_memory_bytes / 2**20:.1f} MiB" if v.valid else
            "invalid:\n" + "\n".join(f"  {f}: {d}" for f, d in v.violations))
    _out(args, {"valid": v.valid, "violations": [{"field": f, "description": d} for f, d in v.violations],
                "fluid_particles": v.fluid_particles, "estimated_steps": v.estimated_steps,
                "estimated_memory_bytes": v.estimated_memory_bytes}, text)
    return EXIT_OK if v.valid else EXIT_INPUT


def cmd_watch(args) -> int:
    c = _client(args)
    if args.json or args.events:
        with _say_waiting(c, args.job, _say_on_stderr):
            for ev in c.watch(args.job, from_seq=args.from_seq):  # _client's on_reconnect
                print(json.dumps(_event_dict(ev)) if args.json else _event_text(ev), flush=True)
        return _exit_for(c.get(args.job))
    _follow(c, args.job, args, show_events=False)
    job, sc = c.with_scenario(args.job)
    print(_job_text(job, sc))
    return _exit_for(job)


def cmd_status(args) -> int:
    job, sc = _client(args).with_scenario(args.job)
    _out(args, job.to_dict(), _job_text(job, sc))
    return EXIT_OK


def _bytes_text(n: float) -> str:
    """1234567 -> '1.2 MB' (decimal units, as the server's messages)."""
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} bytes"


def _duration_text(s: float) -> str:
    if s < 120:
        return f"{s:.0f} s"
    if s < 7200:
        return f"{s / 60:.0f} min"
    if s < 172800:
        return f"{int(s // 3600)} h {int(s % 3600 // 60)} min"
    return f"{s / 86400:.1f} days"


def _info_text(info, address: str) -> str:
    lines = [f"slidewave-server {info.build} at {address}, up {_duration_text(info.uptime_seconds)}"
             + (" - draining: it refuses new jobs and is stopping" if info.draining else "")]
    if info.executor == "slurm":
        lines.append(f"  runs jobs: as Slurm batch jobs, {info.slots} at a time")
    else:
        lines.append(f"  runs jobs: in its own process, {info.slots} at a time, on "
                     f"{info.cores} core{'s' if info.cores != 1 else ''}")
    lines.append(f"  now: {info.running} running, {info.queued} queued (every client's)")
    lines.append(f"  data directory: {_bytes_text(info.data_free_bytes)} free")
    if info.waiting:
        lines.append(f"  waiting: {info.waiting}")
    lines.append(f"  limits per job: {info.max_particles:.6g} particles, {info.max_duration:.6g} s "
                 f"simulated, {info.max_steps:.3g} steps, a {_bytes_text(info.max_result_bytes)} "
                 f"result, {info.max_snapshots} snapshots; {info.max_queued_per_client} queued "
                 f"jobs per client")
    lines.append(f"  you are: {info.principal}")
    return "\n".join(lines)


def _server_info_or_none(c):
    """The server's GetServerInfo, or None from a server older than it."""
    from slidewave.errors import SlidewaveError

    try:
        return c.server_info()
    except SlidewaveError as e:
        if e.code != "UNIMPLEMENTED":
            raise
        return None


def _server_now(info) -> dict:
    """The part of GetServerInfo a plan's --json gives: where its runs queue."""
    return {k: getattr(info, k) for k in ("executor", "slots", "cores", "running", "queued",
                                          "waiting")}


def _server_now_text(info) -> str:
    """What a plan's runs would queue behind on the server now."""
    where = (f"{info.slots} Slurm batch job{'s' if info.slots != 1 else ''} at a time"
             if info.executor == "slurm" else
             f"{info.slots} job{'s' if info.slots != 1 else ''} at a time on {info.cores} cores")
    now = ("idle now" if info.running == 0 and info.queued == 0 else
           f"{info.running} running and {info.queued} queued now (every client's; those "
           "queued at these runs' priority or higher start first)")
    return (f"the server runs {where}, {now}"
            + (f"; queued jobs wait: {info.waiting}" if info.waiting else ""))


def _levels_per_round(args, info) -> tuple[int, str]:
    """safe-level's levels a refinement round (--parallel K, else the
    server's slots, the jobs it runs at once) and why, in words. Each round
    of K levels cuts the bracket into K + 1 parts; its runs share the cores
    (an in-process server divides them among the jobs running) or have
    their own (Slurm). One (bisection) on a server with one slot, the
    default, or one that does not say."""
    from slidewave.safety import MAX_PER_ROUND

    if args.parallel is not None:
        return args.parallel, "--parallel"
    if info is None:
        return 1, "the server does not say its slots"
    k = max(1, min(info.slots, MAX_PER_ROUND))
    return k, (f"the server runs {info.slots} job{'s' if info.slots != 1 else ''} at a time"
               + (" as Slurm batch jobs" if info.executor == "slurm" else ""))


def cmd_info(args) -> int:
    c = _client(args)
    if args.wait > 0:
        c.wait_ready(args.wait)  # ServerUnavailable (exit 3) if it never answers
    info = _server_info_or_none(c)
    if info is None:
        from slidewave.errors import SlidewaveError

        raise SlidewaveError("UNIMPLEMENTED", f"the server at {args.server} is older than "
                                              "GetServerInfo (2026-12-24): it cannot say")
    _out(args, info.to_dict(), _info_text(info, args.server))
    return EXIT_OK


def cmd_list(args) -> int:
    jobs = _client(args).list(state=args.state, label=args.label or "")
    if args.last is not None:
        if args.last < 1:
            print(f"slidewave list: --last {args.last}: must be 1 or more", file=sys.stderr)
            return EXIT_INPUT
        jobs = jobs[-args.last:]
    if args.json:
        print(json.dumps([j.to_dict() for j in jobs], indent=2))
        return EXIT_OK
    print(f"{'job':<34} {'state':<10} {'scenario':<24} {'progress':>13} {'max run-up':>17}")
    for j in jobs:
        s = j.summary
        # A running job: how far it has got of its duration, and its run-up so far.
        so = j.so_far if j.state == "RUNNING" and j.so_far is not None else None
        m = (so or s).max_runup
        ru = f"{m[0]:.2f} m" if len(m) and math.isfinite(m[0]) else "-"
        t = (f"{j.progress.simulated_time:.3g}/{j.progress.duration:.3g} s" if j.progress is not None
             else ("next" if j.queue_position == 0 else f"{j.queue_position} ahead")
             if j.state == "QUEUED" else f"{s.simulated_time:.3g} s")
        state = j.state + ("*" if j.waiting else "")
        print(f"{j.id:<34} {state:<10} {j.scenario_name[:24]:<24} "
              f"{t:>13} {ru + (' so far' if so is not None and ru != '-' else ''):>17}")
    # Why the starred jobs wait (a full data directory on the server), once each.
    for text in dict.fromkeys(j.waiting for j in jobs if j.waiting):
        print(f"* {text}")
    return EXIT_OK


def _one_or_labelled(args, verb: str) -> bool:
    """JOB or --label K=V (a whole sweep or search), one of the two: True
    for --label; a usage error (exit 2) otherwise."""
    if (args.job is None) == (args.label is None):
        raise ValueError(f"slidewave {verb}: give a JOB or --label KEY=VALUE (e.g. --label "
                         "sweep=NAME), one of the two")
    if args.label is not None and "=" not in args.label:
        raise ValueError(f"--label {args.label}: expected KEY=VALUE")
    return args.label is not None


def cmd_cancel(args) -> int:
    c = _client(args)
    if not _one_or_labelled(args, "cancel"):
        job = c.cancel(args.job)
        _out(args, job.to_dict(), _job_text(job))
        return EXIT_OK
    # Every queued or running job with the label: a sweep or a search stopped
    # at once (each keeps its partial results; a rerun under the same name
    # finishes them).
    from slidewave.errors import Conflict, NotFound

    live = [j for j in c.list(label=args.label) if j.state in ("QUEUED", "RUNNING")]
    done = []
    for j in live:
        try:
            done.append(c.cancel(j.id))
        except (Conflict, NotFound):  # it ended (or went) meanwhile
            pass
    counts = {st: sum(j.state == st for j in live) for st in ("QUEUED", "RUNNING")}
    _out(args, {"label": args.label, "cancelled": [j.id for j in done]},
         f"cancelled {len(done)} job{'s' if len(done) != 1 else ''} labelled {args.label} "
         f"({counts['QUEUED']} queued, {counts['RUNNING']} running)")
    return EXIT_OK


def cmd_delete(args) -> int:
    c = _client(args)
    if not _one_or_labelled(args, "delete"):
        c.delete(args.job)
        _out(args, {"deleted": args.job}, f"deleted job {args.job}")
        return EXIT_OK
    # The finished jobs with the label and their results (the disk they take);
    # queued and running ones are left alone, and said.
    jobs = c.list(label=args.label)
    from slidewave.errors import NotFound

    finished = [j for j in jobs if j.done]
    for j in finished:
        try:
            c.delete(j.id)
        except NotFound:  # deleted meanwhile
            pass
    left = len(jobs) - len(finished)
    _out(args, {"label": args.label, "deleted": [j.id for j in finished],
                "left_unfinished": left},
         f"deleted {len(finished)} finished job{'s' if len(finished) != 1 else ''} labelled "
         f"{args.label}" + (f"; {left} not finished, left (cancel them first)" if left else ""))
    return EXIT_OK


def _result_command(args, name: str, work) -> int:
    """Opens args.file as a result file, runs work(result) -> (JSON object,
    text) and prints it; a file that is not a readable slidewave result is
    exit 2, named (slidewave xdmf, series)."""
    from slidewave.results import Result

    try:
        with Result(args.file) as r:
            obj, text = work(r)
    except (OSError, KeyError, ValueError) as e:
        print(f"slidewave {name}: {args.file}: {e}", file=sys.stderr)
        return EXIT_INPUT
    _out(args, obj, text)
    return EXIT_OK


def _require_suffix(flag: str, path, suffix: str, what: str = "") -> None:
    """An output path that must end in `suffix` (a case file given to --out
    would be replaced), refused naming the flag (ValueError: exit 2)."""
    if path and Path(path).suffix.lower() != suffix:
        raise ValueError(f"{flag} {path}: must end in {suffix}" + (f" ({what})" if what else ""))


def cmd_xdmf(args) -> int:
    from slidewave.results import write_xdmf

    def work(r):
        n, out = r.snapshot_count, write_xdmf(args.file)
        return ({"path": str(args.file), "xdmf": str(out), "snapshots": n},
                f"{out} ({n} snapshots of {args.file})")

    return _result_command(args, "xdmf", work)


def cmd_series(args) -> int:
    from slidewave.results import write_series_csv

    out = Path(args.out) if args.out else Path(args.file).with_suffix(".csv")
    _require_suffix("--out", out, ".csv")

    def work(r):
        write_series_csv(r, out)
        return ({"path": str(args.file), "csv": str(out), "samples": len(r.time)},
                f"{out} ({len(r.time)} samples of {args.file})")

    return _result_command(args, "series", work)


def _envelope_curve(e, sc: dict, label: str, marks=(), with_level: bool = False) -> dict:
    """An envelope (a result's, or a job summary's) as plots.envelope_figure
    draws it: labelled by its scenario's name or `label` (and filling level,
    `with_level`), over the scenario's ground."""
    import numpy as np

    from slidewave.results import site_ground

    level = sc.get("site", {}).get("water_level")
    label = sc.get("name") or label
    if with_level and level is not None:
        label += f" at {float(level):g} m"
    dams = []  # crest probes with an elevation: a dam the builder raised from the ground
    for c in sc.get("probes", {}).get("crests", []):
        foot = site_ground(sc, np.array([float(c.get("x", 0.0))]))
        if c.get("elevation") is not None and foot is not None and np.isfinite(foot[0]):
            dams.append((float(c.get("x", 0.0)), float(foot[0]), float(c["elevation"])))
    return {"label": label, "x": e.x, "elevation": e.elevation, "marks": list(marks),
            "water_level": None if level is None else float(level),
            "ground": site_ground(sc, e.x), "dams": dams}


def _ground_ends(scenario: dict) -> tuple[float, float] | None:
    """The x of the site's ground from end to end (None without a site)."""
    xs = [float(p.get("x", 0.0)) for p in scenario.get("site", {}).get("ground", [])]
    return (min(xs), max(xs)) if xs else None


def _job_envelope(job):
    """(envelope, so_far) of a job: its summary's once finished, else a
    running job's so far (Job.so_far.envelope) with so_far True;
    (None, False) without either."""
    if job.summary.envelope is not None:
        return job.summary.envelope, False
    e = job.so_far.envelope if job.so_far is not None else None
    return e, e is not None


class _JobEnvelope:
    """A finished job's envelope (JobSummary.envelope, its wet stretch
    continued dry across the site), or a running one's so far
    (Job.so_far.envelope; .so_far: up to which simulated time, s), read as
    `slidewave envelope` reads a result file's: .envelope, .scenario,
    .ground(x)."""

    def __init__(self, client, job_id: str):
        job, self.scenario = client.with_scenario(job_id)
        e, so_far = _job_envelope(job)
        self.so_far = None
        if so_far:  # up to the time of its latest progress report
            self.so_far = job.progress.simulated_time if job.progress else math.nan
        if e is None:
            raise ValueError(f"job {job_id} ({job.state}) has no envelope in its summary: "
                             + ("it has not started" if job.state == "QUEUED" else
                                "it has not yet reported (its envelope so far comes with its "
                                "progress; a Slurm batch job's from servers since 2026-12-25)"
                                if job.state == "RUNNING" else
                                "a server before 2026-12-24 (seventh session), or a result "
                                "written before 2026-12-24; slidewave download JOB, then "
                                "slidewave envelope FILE"))
        ends = _ground_ends(self.scenario)
        self.envelope = e.padded(*ends) if ends else e

    def ground(self, x):
        from slidewave.results import site_ground

        return site_ground(self.scenario, x)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


JOB_ID = re.compile(r"j[0-9a-f]{16}")  # the server's job ids (service.cpp, newJobId)


def _names_a_job(path: str) -> bool:
    """A RESULT.h5|JOB argument that is a job's id, not a file (a file by
    that name is read as the file)."""
    return not Path(path).exists() and JOB_ID.fullmatch(path) is not None


def cmd_envelope(args) -> int:
    """The water's highest surface along the section (Result.envelope) of one
    result or several (the same site at other fillings, other slides), each a
    result file or a finished job (its summary's envelope, from the server):
    per result its highest column and wet stretch and the reading at each --at
    X (with the ground's elevation and the water's depth over it for a site);
    --out a CSV of every column (one result), --plot a figure of them all."""
    import numpy as np

    from slidewave import plots
    from slidewave.results import Result, envelope_table, write_series_csv

    _require_suffix("--out", args.out, ".csv")
    _require_suffix("--plot", args.plot, ".png")
    if args.out and len(args.files) > 1:
        raise ValueError(f"--out {args.out}: writes one result's columns; give one RESULT.h5 "
                         f"(here {len(args.files)})")
    for x in args.at or []:
        if not math.isfinite(x):
            raise ValueError(f"--at {x}: must be a finite x (m)")

    def one(path: str, r) -> tuple[dict, list[str], dict]:
        e = r.envelope
        if e is None:
            raise ValueError("no /envelope: written before 2026-12-24 (run it again, or "
                             "read the gauges: slidewave series)")
        what = f"the {e.material}" if e.material else "the fluid"
        top = e.highest()
        level = r.scenario.get("site", {}).get("water_level")
        obj = {"path": path, "material": e.material, "dx": e.dx, "since": e.since,
               "water_level": level,
               "highest": None if top is None else dict(zip(("elevation", "x", "time"), top)),
               "at": []}
        so_far = getattr(r, "so_far", None)
        if so_far is not None:
            obj["so_far"] = so_far
        lines = [f"{path}: the highest surface of {what}, columns of {e.dx:g} m"
                 + (f", so far (the job runs; up to t = {so_far:.4g} s)"
                    if so_far is not None else "")
                 + (f", filling {float(level):g} m" if level is not None else "")
                 + (f", since t = {e.since:.4g} s (resumed from a file without it)"
                    if e.since > 0 else "")]
        if top is None:
            lines.append(f"  {what} never reached any column")
        else:
            wet = np.nonzero(np.isfinite(e.elevation))[0]
            lo, hi = e.x[wet[0]] - 0.5 * e.dx, e.x[wet[-1]] + 0.5 * e.dx
            obj["wet_from"], obj["wet_to"] = float(lo), float(hi)
            lines.append(f"  highest {top[0]:.2f} m at x = {top[1]:.4g} m (t = {top[2]:.4g} s); "
                         f"wet from x = {lo:.4g} to {hi:.4g} m")
        marks = []
        for x in args.at or []:
            z, t = e.at(x)
            g = r.ground(np.array([x]))
            ground = None if g is None or not np.isfinite(g[0]) else float(g[0])
            obj["at"].append({"x": x, "elevation": None if math.isnan(z) else z,
                              "time": None if math.isnan(t) else t, "ground": ground,
                              "depth": None if math.isnan(z) or ground is None else z - ground})
            if e.column(x) is None:
                lines.append(f"  x = {x:g} m: outside the domain's columns")
            elif math.isnan(z):
                lines.append(f"  x = {x:g} m: dry all run"
                             + (f" (ground {ground:.2f} m)" if ground is not None else ""))
            else:
                marks.append((x, z))
                lines.append(f"  x = {x:g} m: highest water {z:.2f} m at t = {t:.4g} s"
                             + (f"; ground {ground:.2f} m, {z - ground:.2f} m deep"
                                if ground is not None else ""))
        if args.out:
            write_series_csv(r, args.out, envelope_table(r))
            obj["csv"] = args.out
            lines.append(f"csv  {args.out}")
        return obj, lines, _envelope_curve(r.envelope, r.scenario, Path(path).stem, marks,
                                           with_level=True)

    objs, text, curves = [], [], []
    client = None
    for path in args.files:
        try:
            if _names_a_job(path):
                client = client or _client(args)
                source = _JobEnvelope(client, path)
            else:
                source = Result(path)
            with source as r:
                obj, lines, curve = one(path, r)
        except (OSError, KeyError, ValueError) as e:
            print(f"slidewave envelope: {path}: {e}", file=sys.stderr)
            return EXIT_INPUT
        objs.append(obj)
        text += lines
        curves.append(curve)
    if args.plot:
        plots.envelope_figure(curves, args.plot,
                              title=curves[0]["label"] if len(curves) == 1 else "")
        for o in objs:
            o["plot"] = args.plot
        text.append(f"plot {args.plot}")
    _out(args, objs[0] if len(objs) == 1 else {"results": objs}, "\n".join(text))
    return EXIT_OK


def _amount(v) -> str:
    """A volume or a width for a record: 3,000,000 rather than 3e+06; 0.6 as it is."""
    v = float(v)
    return f"{v:,.0f}" if abs(v) >= 100 else f"{v:g}"


def _run_report(r, path: str, figures: list[str]) -> str:
    """report.md: one run as a record for the file (what ran, what it found,
    the pictures), in Markdown."""
    from slidewave.results import _summary

    sc = r.scenario
    site, num = sc.get("site", {}), sc.get("numerics", {})
    lines = [f"# Run: {sc.get('name') or Path(path).stem}", ""]
    if sc.get("description"):
        lines += [sc["description"], ""]
    lines.append(f"- Result: `{path}`; the scenario it ran: [scenario.json](scenario.json) "
                 "(a case file: `slidewave submit scenario.json` runs it again).")
    if site:
        lines.append(f"- Filling level {site.get('water_level', 0):g} m a.s.l.; ground of "
                     f"{len(site.get('ground', []))} points.")
    materials = {m.get("name", f"material{k}"): m for k, m in enumerate(sc.get("materials", []))}
    for k, ls in enumerate(sc.get("landslides", [])):
        m = materials.get(ls.get("material", ""), {})
        rh = m.get("rheology", {})
        layer = ls.get("layer")
        shape = (f"a layer on {layer.get('bank')} from {layer.get('z_bottom', 0):g} to "
                 f"{layer.get('z_top', 0):g} m, {_amount(layer.get('volume', 0))} m3 on a "
                 f"{_amount(layer.get('width', 0))} m front" if layer else "a polygon")
        lines.append(f"- Slide {k}: {shape}; {ls.get('material', '')}, "
                     f"{m.get('density', 0):g} kg/m3"
                     + (f", yield stress {rh['yield_stress']:g} Pa, consistency "
                        f"{rh.get('consistency', 0):g} Pa s" if "yield_stress" in rh else "")
                     + ".")
    lines.append(f"- Resolution: dx = {float(r.parameters.get('dx', num.get('dx', 0))):g} m, "
                 f"h = {float(r.parameters.get('h', 0)):g} m, sound speed "
                 f"{float(r.parameters.get('sound_speed', 0)):.4g} m/s; "
                 f"{float(r.parameters.get('t_end', 0)):g} s of flow.")
    lines += ["", "What it found (`slidewave summary`):", "", "```text",
              _summary(r, None).replace(str(r.path), Path(path).name), "```", ""]
    captions = {"runup.png": "Run-up on each bank against time (the top of the bank dashed).",
                "envelope.png": "The highest the water reached along the section, over the "
                                "ground before the event.",
                "bodies.png": "The rigid bodies' motion."}
    for f in figures:
        if f.startswith("snapshot-"):
            continue
        lines += [captions.get(f, ""), "", f"![{f}]({f})", ""]
    snaps = [f for f in figures if f.startswith("snapshot-")]
    if snaps:
        lines += ["Four stages (snapshots):", ""] + [f"![{f}]({f})" for f in snaps] + [""]
    lines += ["- A 2D section in the vertical plane (per metre of width) after Gallati, "
              "Braschi & Falappi (2005): read it with the site's 3D geometry and the "
              "uncertainty of the slide's volume and rheology; the run-up is not converged in "
              "dx on sections like Pontesei's (docs/validation.md).", "",
              _record_signature([], computed_by=f"slidewave {r.build or '(build not recorded)'}"
                                + (f", run on by {', '.join(r.continued_by_builds)}"
                                   if r.continued_by_builds else "")), ""]
    return "\n".join(lines)


def _write_report(path: str, out: Path) -> list[str]:
    """One result as a record for the file in `out`: report.md (first of the
    files returned), its figures and scenario.json. OSError, KeyError,
    ValueError for a file that is not a readable result."""
    from slidewave import plots
    from slidewave.results import Result
    from slidewave.safety import bank_tops

    with Result(path) as r:
        out.mkdir(parents=True, exist_ok=True)
        sc = r.scenario
        (out / "scenario.json").write_text(json.dumps(sc, indent=2) + "\n")
        figures = []
        name = sc.get("name") or Path(path).stem
        if r.runup.shape[1]:
            banks = [b for b in str(r.parameters.get("runup_banks", "")).split(",") if b]
            plots.runup_figure(r.time, r.runup, out / "runup.png", title=name, names=banks,
                               tops=bank_tops(sc))
            figures.append("runup.png")
        if r.envelope is not None:
            plots.envelope_figure([_envelope_curve(r.envelope, r.scenario, Path(path).stem)],
                                  out / "envelope.png", title=name)
            figures.append("envelope.png")
        if r.bodies.shape[1]:
            plots.body_figure(r.time, r.bodies, out / "bodies.png", title=name,
                              names=_scenario_names(sc, "bodies", "body"))
            figures.append("bodies.png")
        n = r.snapshot_count
        materials = _scenario_names(sc)
        for i in sorted({0, n // 3, 2 * n // 3, n - 1}) if n else []:
            snap = r.snapshot(i)
            f = f"snapshot-{i:04d}.png"
            plots.frame({"position": snap.position, "kind": snap.kind, "material": snap.material,
                         "velocity": snap.velocity, "time": snap.time}, out / f,
                        materials=materials, title=f"{name}  t = {snap.time:.2f} s")
            figures.append(f)
        (out / "report.md").write_text(_run_report(r, path, figures))
    return [str(out / "report.md")] + [str(out / f) for f in figures] + [str(out / "scenario.json")]


def cmd_report(args) -> int:
    """One result as a record for the file: DIR/report.md with the summary,
    the run-up curve, the envelope, four snapshots and the scenario. A job id
    for the file (a job that succeeded): its result downloaded into DIR first,
    as `run --report` does."""
    path = args.file
    if _names_a_job(path):
        c = _client(args)
        job = c.get(path)
        if job.state != "SUCCEEDED":
            raise ValueError(f"job {path} is {job.state}: a report is written for a job that "
                             "succeeded (slidewave status JOB says why it did not)" if job.done
                             else f"job {path} is {job.state}: a report is written once it has "
                             "succeeded (slidewave watch JOB, then again)")
        Path(args.out).mkdir(parents=True, exist_ok=True)
        path = str(c.download(path, Path(args.out) / f"{path}.h5"))
    try:
        files = _write_report(path, Path(args.out))
    except (OSError, KeyError, ValueError) as e:
        print(f"slidewave report: {args.file}: {e}", file=sys.stderr)
        return EXIT_INPUT
    _out(args, {"report": files[0], "files": files}, "\n".join(files))
    return EXIT_OK


def cmd_download(args) -> int:
    out = _client(args).download(args.job, Path(args.out or f"{args.job}.h5"))
    xdmf = out.with_suffix(".xdmf")
    _out(args, {"job": args.job, "path": str(out), "xdmf": str(xdmf)},
         f"{out}\n{xdmf} (ParaView: the snapshots as a time series)")
    return EXIT_OK


def _say_if_unfinished(job, args, doing: str) -> None:
    """plot and render take what a running job has so far, and say so."""
    if not job.done:
        t = f" (t = {job.progress.simulated_time:.4g} s of {job.progress.duration:.4g})" \
            if job.progress is not None else ""
        print(f"slidewave: job {job.id} is {job.state}{t}: {doing} what it has so far",
              file=sys.stderr)


def _scenario_names(sc: dict, key: str = "materials", kind: str = "material") -> list[str]:
    """The scenario's materials (or bodies, ...) by name (safety.indexed_names)."""
    from slidewave.safety import indexed_names
    return indexed_names(sc, key, kind)


def cmd_plot(args) -> int:
    from slidewave import plots
    from slidewave.safety import bank_tops

    c = _client(args)
    job, sc = c.with_scenario(args.job)
    out = Path(args.out or f"{args.job}-plots")
    out.mkdir(parents=True, exist_ok=True)
    _say_if_unfinished(job, args, "plotting")
    # What the job has so far (a running job is not waited for), read once.
    from slidewave.types import BodySeries, RunupSeries, snapshots_in

    events = list(c.events_so_far(args.job))
    series = RunupSeries.from_events(events)
    files = [plots.runup_figure(series.time, series.runup, out / "runup.png",
                                title=f"{job.scenario_name} ({job.id[:8]})",
                                names=job.summary.runup_names, tops=bank_tops(sc))]
    bodies = BodySeries.from_events(events)
    if bodies.bodies.shape[1]:
        files.append(plots.body_figure(bodies.time, bodies.bodies, out / "bodies.png",
                                       title=f"{job.scenario_name} ({job.id[:8]})",
                                       names=_scenario_names(sc, "bodies", "body")))
    # A finished job's (JobSummary.envelope), or a running one's so far.
    e, so_far = _job_envelope(job)
    if e is not None:
        ends = _ground_ends(sc)
        if ends:  # its wet stretch, drawn across the whole site
            e = e.padded(*ends)
        files.append(plots.envelope_figure(
            [_envelope_curve(e, sc, job.id[:8])], out / "envelope.png",
            title=f"{job.scenario_name} ({job.id[:8]}): the highest water surface"
                  + (" so far" if so_far else "")))
    n = job.summary.snapshots if job.done else snapshots_in(events)
    picks = sorted({0, n // 3, 2 * n // 3, n - 1}) if n else []
    for i in picks:
        snap = c.snapshot(args.job, i)
        files.append(plots.frame(snap, out / f"snapshot-{i:04d}.png", colour=args.colour,
                                 materials=_scenario_names(sc)))
    _out(args, {"files": [str(f) for f in files]}, "\n".join(str(f) for f in files))
    return EXIT_OK


def cmd_render(args) -> int:
    from slidewave import plots

    c = _client(args)
    job, sc = c.with_scenario(args.job)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    n = c.snapshot_count(args.job)
    if n == 0:
        raise ValueError(f"job {args.job} has no snapshots ({job.state})")
    _say_if_unfinished(job, args, "rendering")
    first = c.snapshot(args.job, 0, fields=["position", "kind"])
    r = first["position"]
    pad = 0.02 * (r[:, 0].max() - r[:, 0].min())
    limits = (r[:, 0].min() - pad, r[:, 0].max() + pad, r[:, 1].min() - pad, r[:, 1].max() + pad)
    files = []
    bar = Bar(n, "render", enabled=not args.no_progress and not args.json)
    for k, i in enumerate(range(0, n, args.every)):
        snap = c.snapshot(args.job, i)
        files.append(plots.frame(snap, out / f"frame-{i:04d}.png", colour=args.colour, limits=limits,
                                 title=f"{job.scenario_name}  t = {snap['time']:.2f} s",
                                 materials=_scenario_names(sc)))
        bar.update_to(i + 1)
    bar.close()
    _out(args, {"frames": [str(f) for f in files]}, f"{len(files)} frames in {out}/")
    return EXIT_OK


MAX_VARY_VALUES = 1000  # per --vary; a step typed too small would otherwise hang the client


def parse_vary(spec: str) -> tuple[str, list[float]]:
    """"name=a:b:step" (inclusive) or "name=v1,v2,..."; finite numbers, at
    most MAX_VARY_VALUES of them."""
    name, sep, values = spec.partition("=")
    if not sep or not values:
        raise ValueError(f"--vary {spec}: expected name=start:stop:step or name=v1,v2,...")

    def number(x: str) -> float:
        try:
            v = float(x)
        except ValueError:
            raise ValueError(f"--vary {spec}: '{x}' is not a number") from None
        if not math.isfinite(v):
            raise ValueError(f"--vary {spec}: '{x}' is not a finite number")
        return v

    if ":" in values:
        parts = values.split(":")
        if len(parts) != 3:
            raise ValueError(f"--vary {spec}: a range is start:stop:step")
        a, b, st = (number(x) for x in parts)
        if st <= 0 or b < a:
            raise ValueError(f"--vary {spec}: needs step > 0 and stop >= start")
        n = int(math.floor((b - a) / st + 1e-9)) + 1
        if n > MAX_VARY_VALUES:
            raise ValueError(f"--vary {spec}: gives {n:.3g} values, at most {MAX_VARY_VALUES}")
        return name, [a + k * st for k in range(n)]
    vals = [number(x) for x in values.split(",")]
    if len(vals) > MAX_VARY_VALUES:
        raise ValueError(f"--vary {spec}: gives {len(vals)} values, at most {MAX_VARY_VALUES}")
    return name, vals


# A submission refused because the client's queued jobs are at the server's
# limit (--max-queued) is tried again this often (_QueueFeeder).
QUEUE_FULL = "queued jobs per client is reached"
QUEUE_RETRY = 2.0


class _QueueFeeder:
    """Client.submit for a sweep or search with more runs than the server
    takes queued from one client (--max-queued): a run refused for that is
    submitted again every QUEUE_RETRY s, `tick()` called meanwhile (a bar),
    until one of the client's queued jobs has started. Said once. Before
    2026-12-24 such a sweep stopped at the first run refused (exit 2), the
    runs before it left queued."""

    def __init__(self, c, say, tick=lambda: None):
        self.c, self.say, self.tick, self.told = c, say, tick, False

    def submit(self, *args, **kwargs):
        from slidewave.errors import ResourceLimit

        while True:
            try:
                return self.c.submit(*args, **kwargs)
            except ResourceLimit as e:
                if QUEUE_FULL not in e.message:
                    raise
                if not self.told:
                    self.say(f"slidewave: {e.message.partition(': ')[2]} (the server's "
                             "--max-queued): the other runs are submitted as queued ones start")
                    self.told = True
                until = time.monotonic() + QUEUE_RETRY
                while time.monotonic() < until:
                    self.tick()
                    time.sleep(0.2)


def _finished_if_cancelled(c, job, sc: dict, request_id: str, labels: dict, say) -> object:
    """The job of a sweep or search that a rerun finds CANCELLED (its owner
    cancelled it, say to free the server): finished by a new job from where
    it stopped (continue_job), under a request id made from the run's, so that
    the next rerun finds that job in turn; one cancelled as well is finished
    by another. A job cancelled before it ran (no checkpoint) is run afresh.
    `say` gets one line per job started."""
    from slidewave.errors import Conflict

    for k in range(1, 10):
        if job.state != "CANCELLED":
            break
        rid = f"{request_id[:54]}-finish{k}"
        try:
            on = c.submit(sc, request_id=rid, labels=labels, continue_job=job.id)
            say(f"job {job.id} was cancelled at t = {job.summary.simulated_time:.4g} s; "
                f"job {on.id} runs it on from there")
        except Conflict as e:
            if "no checkpoint" not in e.message:
                raise
            # Its own request id: the one refused above may not name a job
            # without continue_job (the server would call that a conflict).
            on = c.submit(sc, request_id=f"{request_id[:54]}-again{k}", labels=labels)
            say(f"job {job.id} was cancelled before it ran; job {on.id} runs it")
        job = on
    return job


def _record_case(args, base: dict) -> str:
    """A record's (sweep.md, safe-level.md) line naming the case it ran."""
    return (f"- Case: `{args.case}` (scenario \"{base.get('name', '')}\")"
            + (", with " + ", ".join(f"`--set {x}`" for x in args.set) if args.set else "")
            + (", on the sections " + ", ".join(f"{k} `{f}`" for k, f in enumerate(args.section))
               if getattr(args, "section", None) else ""))


def _record_signature(builds: list[str], computed_by: str | None = None) -> str:
    """A record's last line: the server builds that computed it (or
    `computed_by`, in words), the client that wrote it, and when."""
    import datetime

    from slidewave import __version__ as client_version

    if computed_by is None:
        computed_by = f"slidewave-server {', '.join(builds) or '(build not reported)'}"
    return (f"Computed by {computed_by}; "
            f"written by the slidewave client {client_version} on "
            f"{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC.")


def _sweep_report(sweep_id: str, args, base: dict, names: list[str], rows: list[dict],
                  builds: list[str]) -> str:
    """sweep.md: the sweep as a record for the file (what was varied, every
    run with its job id, the figure, the build), in Markdown."""
    def num(v, fmt):
        return "-" if v is None else format(v, fmt)

    site = any(r["max_elevation"] is not None for r in rows)
    water = [k for k in rows[0] if k.startswith("water x=")]  # --water-at
    head = names + ["status", "max run-up (m)", "at t (s)"] + (["reaches (m a.s.l.)"] if site
                                                                 else []) + ["overtopping (m2/m)"]
    head += [f"{k} (m)" for k in water] + ["job"]
    lines = [f"# Sweep {sweep_id}", "",
             _record_case(args, base),
             "- Varied: " + "; ".join(f"`--vary {v}`" for v in args.vary)
             + f" ({len(rows)} runs).",
             f"- Resolution: dx = {base.get('numerics', {}).get('dx', 0):g} m, "
             f"{base.get('numerics', {}).get('duration', 0):g} s of flow per run.", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [f"{r[n]:g}" for n in names] + [
            r["status"], num(r["max_runup"], ".2f") + (" (top of the bank)" if r["at_bank_top"]
                                                       else ""),
            num(r["max_runup_time"], ".1f")] + ([num(r["max_elevation"], ".2f")] if site else []) + [
            num(r["overtopping"], ".3g")] + [num(r[k], ".2f") for k in water] + [f"`{r['job']}`"]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "![run-up against the varied parameter](sweep.png)", ""]
    if any(r["at_bank_top"] for r in rows):
        lines += ["Where the water reached the top of the bank the run-up is capped there: the "
                  "wave could run higher on a longer bank; the overtopping says how much went "
                  "past the crest.", ""]
    failed = [r for r in rows if r["status"] != "SUCCEEDED"]
    if failed:
        lines += [f"{len(failed)} run{'s' if len(failed) > 1 else ''} did not succeed: "
                  + ", ".join(f"`{r['job']}` {r['status']}" for r in failed)
                  + " (`slidewave status JOB` says why).", ""]
    lines += [_record_signature(builds), ""]
    return "\n".join(lines)


def cmd_sweep(args) -> int:
    from slidewave import plots
    from slidewave.scenario import apply_settings

    base = _load_case(args)
    varied = [parse_vary(v) for v in args.vary]
    names = [n for n, _ in varied]
    runs = math.prod(len(vals) for _, vals in varied)
    if runs > MAX_VARY_VALUES:
        raise ValueError(f"--vary: the values make {runs} runs, at most {MAX_VARY_VALUES} in one "
                         "sweep (split it; each part under its own --name)")
    grid = list(itertools.product(*[vals for _, vals in varied]))
    from slidewave.safety import parse_water_places

    ends = _ground_ends(base)
    if args.water_at and not ends:
        raise ValueError(f"--water-at: {args.case} has no site (site.ground) to read the water on")
    places = parse_water_places(args.water_at, ends)
    c = _client(args)
    sweep_id = args.name or f"sweep-{uuid.uuid4().hex[:8]}"
    out = Path(args.out or sweep_id)
    jobs = []
    scenarios = {}  # by job id

    def say(line: str) -> None:
        if not args.json:
            print(line, flush=True)

    cases = []
    for combo in grid:  # as --set would (a section first, the others on the case on it)
        sc = apply_settings(base, [f"{_path(n)}={v!r}" for n, v in zip(names, combo)],
                            args.section)
        sc["name"] = f"{base.get('name', 'case')}-" + "-".join(f"{n}{v:g}" for n, v in zip(names, combo))
        cases.append((combo, sc))
    # Every run is checked before any is submitted: a grid point the server
    # refuses (a slide too small for the spacing, a level above a rim) is named
    # with what is wrong, and nothing runs. Before 2026-12-23 (third session)
    # the sweep stopped at the first such point with the server's message
    # alone, the runs before it submitted and left running.
    invalid, plan = [], []
    for combo, sc in cases:
        v = c.validate(sc)
        if not v.valid:
            invalid.append((combo, v.violations))
        plan.append((combo, v))
    if invalid:
        print(f"slidewave sweep: {len(invalid)} of {len(cases)} runs are not valid scenarios; "
              "nothing was submitted:", file=sys.stderr)
        for combo, violations in invalid:
            where = ", ".join(f"{n}={v:g}" for n, v in zip(names, combo))
            for field, why in violations:
                print(f"  {where}: {field}: {why}", file=sys.stderr)
        return EXIT_INPUT
    if args.dry_run:
        # The plan, checked by the server, and nothing submitted.
        runs = [dict(zip(names, combo), fluid_particles=v.fluid_particles,
                     estimated_steps=v.estimated_steps) for combo, v in plan]
        total = sum(r["fluid_particles"] * r["estimated_steps"] for r in runs)
        # The compute it takes at the rate this server ran your last finished
        # jobs (their particle-steps per second, the median of up to 10).
        rates = [j.summary.particle_steps_per_second for j in c.list(state="SUCCEEDED")[-10:]
                 if j.summary.particle_steps_per_second > 0]
        rate = float(sorted(rates)[len(rates) // 2]) if rates else None
        seconds = total / rate if rate else None
        info = _server_info_or_none(c)
        if args.json:
            print(json.dumps({"sweep": sweep_id, "runs": runs, "particle_steps_at_least": total,
                              "rate_of_recent_jobs": rate, "recent_jobs": len(rates),
                              "compute_seconds_at_least": seconds,
                              "server": None if info is None else _server_now(info)},
                             indent=2))
        else:
            print(f"sweep {sweep_id}: {len(runs)} runs, all valid (dry run: nothing submitted)")
            print("  ".join(f"{n:>14}" for n in names) + f"  {'particles':>10}  {'steps >=':>10}")
            for r in runs:
                print("  ".join(f"{r[n]:>14.6g}" for n in names)
                      + f"  {r['fluid_particles']:>10}  {r['estimated_steps']:>10}")
            print(f"at least {total:.3g} particle-steps in all (steps: eq. (10) with the fluid at "
                  "rest; a run takes more as the flow speeds up)")
            if seconds is not None:
                print(f"at least {seconds / 60:.3g} min of compute at {rate:.3g} particle-steps/s, "
                      f"the median rate of your last {len(rates)} finished job"
                      f"{'s' if len(rates) > 1 else ''} here"
                      + (f"; as Slurm batch jobs, {min(info.slots, len(runs))} at a time: "
                         f"about {seconds / min(info.slots, len(runs)) / 60:.3g} min of wall "
                         "time once they start" if info is not None and info.executor == "slurm"
                         else " (runs side by side in several slots share the cores: about the "
                         "sweep's wall time)"))
            if info is not None:
                print(_server_now_text(info))
        return EXIT_OK
    out.mkdir(parents=True, exist_ok=True)
    # One bar for the grid: simulated time summed over the jobs. Each run is
    # followed from its submission on: a sweep larger than the server's queue
    # limit per client is submitted as its queued runs start (_QueueFeeder).
    done_t: dict[str, float] = {}
    finals = {}
    errors = []
    bar = Bar(sum(float(sc["numerics"]["duration"]) for _, sc in cases), f"sweep {sweep_id}",
              enabled=not args.no_progress)
    lock = threading.Lock()
    told = _reconnecting(bar.say)  # said once for all the runs followed

    def reconnecting(why: str, away: float) -> None:
        with lock:
            told(why, away)

    def follow(jid: str, duration: float) -> None:
        try:
            for ev in c.watch(jid, on_reconnect=reconnecting):
                if ev.kind == "progress":
                    with lock:
                        done_t[jid] = ev.progress.simulated_time
            with lock:
                done_t[jid] = duration
            finals[jid] = c.get(jid)
        except Exception as e:  # noqa: BLE001 - reported below, the sweep goes on
            errors.append((jid, e))

    def say_locked(text: str) -> None:
        with lock:
            bar.say(text)

    def tick() -> None:
        with lock:
            bar.update_to(sum(done_t.values()))

    feeder = _QueueFeeder(c, say_locked, tick)
    threads = []
    with _say_runs_waiting(c, f"sweep={sweep_id}", say_locked):
        for combo, sc in cases:
            rid = f"{sweep_id}-" + "-".join(f"{v:g}" for v in combo)
            rid = rid[:64].replace("+", "")
            job = feeder.submit(sc, request_id=rid, labels={"sweep": sweep_id})
            job = _finished_if_cancelled(feeder, job, sc, rid, {"sweep": sweep_id}, say)
            duration = float(sc["numerics"]["duration"])
            jobs.append((combo, job.id, duration))
            scenarios[job.id] = sc
            with lock:
                done_t[job.id] = 0.0
            threads.append(threading.Thread(target=follow, args=(job.id, duration), daemon=True))
            threads[-1].start()
        say(f"sweep {sweep_id}: {len(jobs)} jobs submitted")
        while any(t.is_alive() for t in threads):
            tick()
            time.sleep(0.2)
    bar.update_to(sum(done_t.values()))
    bar.close()

    from slidewave.safety import (bank_tops, gauge_maxima, over_the_top, reached_elevation,
                                  water_maxima)

    rows = []
    no_envelope = []  # runs whose summary has none (an older server): their water columns empty
    gauge_names = _scenario_names(base.get("probes", {}), "gauges", "gauge")
    for combo, jid, _ in jobs:
        job = finals.get(jid)
        s = job.summary if job else None
        ru = float(s.max_runup[0]) if s is not None and len(s.max_runup) else None
        if ru is not None and not math.isfinite(ru):
            ru = None
        tops = bank_tops(scenarios[jid])
        row = dict(zip(names, combo))
        row.update({
            "job": jid,
            "status": job.state if job else "UNKNOWN",
            "max_runup": ru,
            "max_runup_time": float(s.max_runup_time[0]) if s is not None and len(s.max_runup_time) else None,
            # The elevation the wave reached (m a.s.l.): what a crest or a road is
            # compared with, and what safe-level tests (empty without a site).
            "max_elevation": (reached_elevation(s, scenarios[jid])
                              if ru is not None and "site" in scenarios[jid] else None),
            "overtopping": float(s.overtopping[0]) if s is not None and len(s.overtopping) else None,
            # The run-up reached the top of its bank: capped there (safety.over_the_top).
            "at_bank_top": (over_the_top(ru, tops[0] if tops else None,
                                         float(scenarios[jid]["numerics"]["dx"]))
                            if ru is not None else None),
            "wall_seconds": s.wall_seconds if s is not None else None,
            # A stop limit of the case (probes.stop_when) ended the run here, s:
            # its readings are those up to then.
            "stopped_at": s.simulated_time if s is not None and s.stopped else None,
        })
        # Each gauge's highest surface (m a.s.l.; empty where dry), as safe-level
        # --gauge-below judges it.
        highest = (gauge_maxima(s, dict.fromkeys(gauge_names)) if s is not None
                   else dict.fromkeys(gauge_names, math.nan))
        for g in gauge_names:
            row[f"gauge {g}"] = None if math.isnan(highest[g]) else highest[g]
        # The water's highest surface at each --water-at place (the job's
        # envelope; empty where dry), as safe-level --water-below judges it.
        water = dict.fromkeys(places, math.nan)
        if places and s is not None and (s.steps or s.stopped):
            if s.envelope is None:
                no_envelope.append(jid)
            else:
                water = water_maxima(s, places)
        for key in places:
            row[f"water x={key}"] = None if math.isnan(water[key]) else water[key]
        rows.append(row)
    table = out / "sweep.csv"
    with open(table, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if v is None else v) for k, v in r.items()})
    x_key = "water_level" if "water_level" in names else names[0]
    figure = plots.sweep_figure(rows, x_key, out / "sweep.png", [n for n in names if n != x_key])
    builds = sorted({f.summary.build for f in finals.values() if f.summary.build})
    report = out / "sweep.md"
    report.write_text(_sweep_report(sweep_id, args, base, names, rows, builds))
    result = {"sweep": sweep_id, "csv": str(table), "plot": str(figure), "report": str(report),
              "rows": rows}
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        site = any(r["max_elevation"] is not None for r in rows)
        print(f"{'  '.join(f'{n:>14}' for n in names)}  {'status':>10}  {'max run-up':>10}  {'at t':>7}  "
              + (f"{'reaches':>12}  " if site else "") + f"{'overtop':>8}")
        for r in rows:
            print("  ".join(f"{r[n]:>14.6g}" for n in names) + f"  {r['status']:>10}  "
                  + (f"{r['max_runup']:>7.2f} m{'*' if r['at_bank_top'] else ' '}"
                     if r["max_runup"] is not None else f"{'-':>10}")
                  + (f"  {r['max_runup_time']:>5.1f} s" if r["max_runup_time"] is not None else "")
                  + (f"  {r['max_elevation']:>10.2f} m" if r["max_elevation"] is not None
                     else (f"  {'-':>12}" if site else ""))
                  + (f"  {r['overtopping']:>8.3g}" if r["overtopping"] is not None else ""))
        stopped = [r for r in rows if r["stopped_at"] is not None]
        if stopped:
            print(f"{len(stopped)} run{'s' if len(stopped) > 1 else ''} ended by the case's stop "
                  "limits (probes.stop_when): their readings are those up to then (sweep.csv "
                  "stopped_at)")
        if any(r["at_bank_top"] for r in rows):
            print("* the water reached the top of the bank: the run-up is capped there, the wave "
                  "could run higher on a longer bank (overtop: what went past the crest)")
        print(f"table {table}\nplot  {figure}\nreport {report}")
    for jid, e in errors:
        print(f"slidewave: job {jid}: {e}", file=sys.stderr)
    if no_envelope:
        print(f"slidewave: {len(no_envelope)} run{'s' if len(no_envelope) > 1 else ''} came back "
              "without an envelope (a server older than the seventh session of 2026-12-24): "
              "their --water-at columns are empty", file=sys.stderr)
    ok = all(r["status"] == "SUCCEEDED" for r in rows) and not errors
    return EXIT_OK if ok else EXIT_JOB_FAILED


def cmd_run(args) -> int:
    c = _client(args)
    c.wait_ready(30)
    job = c.submit(_load_case(args))
    if not args.json:
        print(f"submitted {args.case} as job {job.id}", flush=True)
    # --json: JSON lines, each event as `watch --json` prints it, then the
    # finished job: {"kind": "job", "job": {...}, "result": path or null}.
    # Why it waits, while it does, goes to stderr.
    with _say_waiting(c, job.id, _say_on_stderr):
        for ev in c.watch(job.id):  # _client's on_reconnect says a lost server
            if not args.quiet or ev.kind == "state":
                print(json.dumps(_event_dict(ev)) if args.json else _event_text(ev), flush=True)
    job, sc = c.with_scenario(job.id)
    if not args.json:
        print(_job_text(job, sc))
    # --report without --download: the result goes into the report's directory.
    where = args.download or (str(Path(args.report) / f"{job.id}.h5") if args.report else None)
    if where and args.report:
        Path(args.report).mkdir(parents=True, exist_ok=True)
    out = c.download(job.id, where) if where and job.done else None
    # A record for the file of a run that ended: not of one that failed or was cancelled.
    report = (_write_report(str(out), Path(args.report))[0]
              if out and args.report and job.state == "SUCCEEDED" else None)
    if args.json:
        print(json.dumps({"kind": "job", "job": job.to_dict(),
                          "result": str(out) if out is not None else None,
                          "report": report}), flush=True)
    elif out is not None:
        print(f"  result: {out} (ParaView: {out.with_suffix('.xdmf')})")
        if report:
            print(f"  report: {report}")
        elif args.report:
            print(f"  report: none, the job ended {job.state}")
    return _exit_for(job)


def cmd_impulse(args) -> int:
    from slidewave.impulse import heller_hager_2d

    if (args.area is None) == (args.volume is None):
        raise ValueError("give the slide's cross-section as --area, or as --volume and --width")
    if args.volume is not None:
        if args.width is None:
            raise ValueError("--width: required with --volume (the slide's lateral width, m)")
        if not math.isfinite(args.width) or args.width <= 0:
            raise ValueError(f"--width: is {args.width:g}, must be a positive number")
        area = args.volume / args.width
    else:
        area = args.area
    flags = {"slide_speed": "--speed", "slide_thickness": "--thickness",
             "slide_area": "--volume / --width" if args.volume is not None else "--area",
             "depth": "--depth", "angle": "--angle", "slide_density": "--density",
             "water_density": "--water-density", "x": "--at"}
    try:
        w = heller_hager_2d(slide_speed=args.speed, slide_thickness=args.thickness,
                            slide_area=area, depth=args.depth, angle=args.angle,
                            slide_density=args.density, water_density=args.water_density)
        at = [(x, w.height_at(x)) for x in args.at or []]
    except ValueError as e:  # name the command line's flag, not the function's argument
        name, _, rest = str(e).partition(":")
        raise ValueError(f"{flags.get(name, name)}:{rest}") from None
    if args.json:
        print(json.dumps({**w.to_dict(), "slide_area": area,
                          "heights_at": [{"x": x, "height": H} for x, H in at]}, indent=2))
    else:
        print(f"Heller & Hager (2010), 2D: F {w.froude:.4g}, S {w.thickness:.4g}, "
              f"M {w.mass:.4g}, P {w.product:.4g}")
        print(f"  maximum amplitude a_M {w.amplitude:.4g} m, height H_M {w.height:.4g} m")
        print(f"  at x_M {w.distance:.4g} m from the impact point, period T_M {w.period:.4g} s")
        for x, H in at:
            print(f"  wave height at x = {x:g} m: {H:.4g} m")
    for o in w.outside:
        print(f"slidewave: warning: {o}: the estimate is an extrapolation", file=sys.stderr)
    return EXIT_OK


FEW_PARTICLES = 5  # overtopping this thin is named in particles (safe-level)


def _thin_overtopping(evaluations) -> tuple[list, list]:
    """The evaluations whose overtopping is under FEW_PARTICLES particles:
    (those of whole runs, those of runs stopped by a limit). A run stopped at
    its first water past a crest (--no-overtopping), or by another limit
    just after, has a particle or two over by then whatever the whole run
    would have (403 m2/m at 755 m over the dam of cases/dam-overtopping.json):
    not spray, only not yet more."""
    thin = sorted((e for e in evaluations if 0 < e.overtopping_particles < FEW_PARTICLES),
                  key=lambda e: e.level)
    return ([e for e in thin if e.stopped_at is None],
            [e for e in thin if e.stopped_at is not None])


def _levels_text(evaluations) -> str:
    return ", ".join(f"{e.level:g}" for e in evaluations)


def _point_limits(args, e=None) -> list[tuple[str, str, float, float]]:
    """safe-level's limits at a gauge (--gauge-below) or at a place or stretch
    of the section (--water-below), each as (column, where, limit, reading):
    its column name in the tables ("gauge road", "water x=400:500"), where in
    words ("gauge road", "x = 400 to 500 m"), its elevation, and the highest
    surface the run `e` (an Evaluation) read there (NaN: dry, or no run)."""
    from slidewave.safety import stretch_text

    out = []
    for name, z in (getattr(args, "gauge_limits", None) or {}).items():
        out.append((f"gauge {name}", f"gauge {name}", z,
                    e.gauges.get(name, math.nan) if e is not None else math.nan))
    for key, (x1, x2, z) in (getattr(args, "water_limits", None) or {}).items():
        out.append((f"water x={key}", stretch_text(x1, x2), z,
                    e.water.get(key, math.nan) if e is not None else math.nan))
    return out


def _over_text(args, e) -> list[str]:
    """Each point limit the run `e` broke: "the water at gauge road reaches
    806.10 m"."""
    return [f"the water at {where} reaches {v:.2f} m" for _, where, z, v in _point_limits(args, e)
            if v > z]


def _limits_text(args) -> str:
    """safe-level's criteria in words: "the wave at or below 880 m, gauge road
    at or below 805 m and no overtopping"."""
    parts = []
    if args.max_elevation is not None:
        parts.append(f"the wave at or below {args.max_elevation:g} m")
    limits = getattr(args, "gauge_limits", None)
    if limits is None:  # --vary's table: the raw NAME=Z (each search has parsed them)
        limits = {g.partition("=")[0]: g.partition("=")[2] for g in args.gauge_below or []}
    for name, z in limits.items():
        parts.append(f"gauge {name} at or below {z if isinstance(z, str) else f'{z:g}'} m")
    water = getattr(args, "water_limits", None)
    if water is None:  # --vary's table: the raw X1:X2=Z
        for spec in getattr(args, "water_below", None) or []:
            where, _, z = spec.rpartition("=")
            parts.append(f"the water at x = {where.replace(':', ' to ')} m at or below {z} m")
    else:
        from slidewave.safety import stretch_text
        for x1, x2, z in water.values():
            parts.append(f"the water at {stretch_text(x1, x2)} at or below {z:g} m")
    if args.no_overtopping:
        parts.append("no overtopping")
    if not parts:
        return "no limit"
    return ", ".join(parts[:-1]) + (" and " if len(parts) > 1 else "") + parts[-1]


def _refinement_text(r) -> str:
    """How a search went on after its first pass, in words."""
    if r.rounds == 0:
        return "no refinement needed"
    if r.refined_runs == r.rounds:
        return f"bisection, {r.rounds} run{'s' if r.rounds != 1 else ''}"
    return (f"{r.rounds} round{'s' if r.rounds != 1 else ''} of up to "
            f"{r.per_round} levels side by side, {r.refined_runs} runs")


def _safe_level_report(r, search_id: str, args, base: dict, confirmation, confirm_dx,
                       builds: list[str]) -> str:
    """safe-level.md: the search as a record for the file (what was asked,
    the answer, every run, what the answer rests on), in Markdown."""
    runup = base["probes"]["runup"][0]
    bank = runup.get("name") or runup.get("bank") or "the first run-up probe"
    num = base.get("numerics", {})
    limit_lines = []
    if args.max_elevation is not None:
        limit_lines.append(f"- The wave must stay at or below {args.max_elevation:g} m a.s.l. on "
                           f"{bank}" + (", and no water past any crest probe"
                                        if args.no_overtopping else "") + ".")
    elif args.no_overtopping:
        limit_lines.append("- No water may pass any crest probe.")
    for _, where, z, _ in _point_limits(args):
        limit_lines.append(f"- The water's surface at {where} must stay at or below "
                           f"{z:g} m a.s.l." + (" (the highest it reached over the run, from the "
                                                "job's envelope)" if where.startswith("x =")
                                                else ""))
    if r.safe_level is None:
        answer = f"**No safe level** in {r.lo:g}-{r.hi:g} m: the lowest level is unsafe."
    elif r.unsafe_level is None:
        answer = f"**The whole range is safe**, up to {r.hi:g} m."
    else:
        answer = (f"**Highest safe filling level: {r.safe_level:.3f} m a.s.l.** (unsafe at "
                  f"{r.unsafe_level:.3f} m).")
    lines = [f"# Highest safe filling level: {search_id}", "",
             _record_case(args, base), *limit_lines,
             f"- Searched: `site.water_level` from {r.lo:g} to {r.hi:g} m, to {r.tolerance:g} m "
             f"({args.grid} levels first, then {_refinement_text(r)}); {len(r.evaluations)} "
             "runs.",
             f"- Resolution: dx = {num.get('dx', 0):g} m, {num.get('duration', 0):g} s of flow "
             "per run.", "", answer, ""]
    if confirmation is not None:
        lines += [(f"Confirmed at dx = {confirm_dx:g} m: the wave reaches "
                   f"{confirmation.elevation:.2f} m at {r.safe_level:.3f} m."
                   if confirmation.safe else
                   f"**Not confirmed** at dx = {confirm_dx:g} m: at {r.safe_level:.3f} m the "
                   f"wave {_reaches(confirmation)} there. The answer depends on the "
                   "resolution: search again at the finer spacing.")
                  + f" (job `{confirmation.job}`)", ""]
    elif confirm_dx is None:
        lines += ["Not confirmed at a finer spacing (`--confirm-dx`): the run-up grows as dx "
                  "falls on sections like this one (docs/validation.md).", ""]
    points = [col for col, _, _, _ in _point_limits(args)]
    lines += ["| water level (m) | the wave reaches (m) | top of the bank (m) | overtopping "
              "(m2/m) | " + "".join(f"{col} (m) | " for col in points) + "verdict | job |",
              "|---|---|---|---|" + "---|" * len(points) + "---|---|"]
    for e in sorted(r.evaluations, key=lambda e: e.level):
        top = "" if e.capped_at is None else f"{e.capped_at:.2f}" + (
            " (below the limit: undecided)" if e.undecided else " (reached)")
        cells = "".join(("dry" if math.isnan(v) else f"{v:.2f}") + " | "
                        for _, _, _, v in _point_limits(args, e))
        verdict = "safe" if e.safe else "UNSAFE" + (
            "" if e.stopped_at is None else f" (stopped at {e.stopped_at:.4g} s)")
        lines.append(f"| {e.level:.3f} | {e.elevation:.2f} | {top} | {e.overtopping:.3g} | "
                     f"{cells}{verdict} | `{e.job}` |")
    lines += ["", "![elevation reached against filling level](safe-level.png)", "",
              "What the answer rests on:", ""]
    if not r.monotone:
        lines.append("- **A safe level lies above an unsafe one** among the runs: the run-up "
                     "does not grow steadily with the filling here; the answer is the highest "
                     "safe level below the lowest unsafe one.")
    thin, first_over = _thin_overtopping(r.evaluations)
    if thin:
        lines.append(f"- At {_levels_text(thin)} m the overtopping is "
                     f"under {FEW_PARTICLES} particles: a tongue or spray too thin for the "
                     "run-up probe; a finer dx tells whether it is real.")
    if first_over:
        lines.append(f"- At {_levels_text(first_over)} m the run stopped, unsafe, with under "
                     f"{FEW_PARTICLES} particles past a crest by then: `--full-runs` says how "
                     "much passes, a finer dx whether a tongue that thin is real.")
    stopped = [e for e in r.evaluations if e.stopped_at is not None]
    if stopped:
        lines.append(f"- {len(stopped)} of the {len(r.evaluations)} runs ended once they showed "
                     "their level unsafe (the limit passed: a maximum that only grows); their "
                     "readings are those up to then, at least what the whole run gives. "
                     "`--full-runs` runs each its whole duration.")
    if any(e.capped_at is not None for e in r.evaluations):
        lines.append("- Where the wave reached the top of the bank, the run-up probe can read "
                     "no higher: the run counts as unsafe when that top is below the limit.")
    lines += ["- A 2D section in the vertical plane (per metre of width) after Gallati, "
              "Braschi & Falappi (2005): a screening answer, to be read with the site's "
              "3D geometry and the uncertainty of the slide's volume and rheology.",
              "- Every run is a job on the server, with its HDF5 result "
              "(`slidewave download JOB`) and its scenario (`slidewave scenario JOB`).", "",
              _record_signature(builds), ""]
    return "\n".join(lines)


def _write_safe_level(r, out: Path, search_id: str, args, report: str | None = None) -> dict:
    """safe-level.csv (one row per run, by level), safe-level.png and, given
    its text, the report safe-level.md in `out`."""
    from slidewave import plots

    table = out / "safe-level.csv"
    rows = sorted(r.evaluations, key=lambda e: e.level)
    with open(table, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["water_level", "max_elevation", "overtopping", "overtopping_particles",
                    "safe", "job", "status", "capped_at", "undecided", "stopped_at"]
                   + [col for col, _, _, _ in _point_limits(args)])
        for e in rows:
            w.writerow([e.level, e.elevation, e.overtopping, e.overtopping_particles,
                        int(e.safe), e.job, e.status,
                        "" if e.capped_at is None else e.capped_at, int(e.undecided),
                        "" if e.stopped_at is None else e.stopped_at]
                       + ["" if math.isnan(v) else v for _, _, _, v in _point_limits(args, e)])
    title = f"{search_id}: {_limits_text(args)}"
    figure = plots.safe_level_figure(rows, args.max_elevation, r.safe_level, r.unsafe_level,
                                     out / "safe-level.png", title)
    files = {"table": str(table), "plot": str(figure)}
    if report is not None:
        (out / "safe-level.md").write_text(report)
        files["report"] = str(out / "safe-level.md")
    return files


def _reaches(e) -> str:
    """"reaches 8.80 m", or for a run a stop limit ended "reaches at least
    8.61 m (its run stopped at t = 1.32 s, past the limit)"."""
    if e.stopped_at is None:
        return f"reaches {e.elevation:.2f} m"
    return (f"reaches at least {e.elevation:.2f} m (its run stopped at t = {e.stopped_at:.4g} s, "
            "past the limit)")


def _whole_where_stopped_but_safe(out: list, say, run_whole) -> list:
    """safe-level's evaluations of one batch, each said (`say`), but those a
    stop limit ended that `judge` calls safe all the same: those levels run
    again whole (`run_whole(levels)`, which says its own) and their
    evaluations take the place of the stopped ones, in order."""
    again = [e.level for e in out if e.safe and e.stopped_at is not None]
    for e in out:
        if e.level not in again:
            say(e)
    if not again:
        return out
    whole = {e.level: e for e in run_whole(again)}
    return [whole[e.level] if e.level in again else e for e in out]


def _level_line(e) -> str:
    """One evaluated filling level of safe-level's table."""
    n = e.overtopping_particles
    few = f" ({n:.0f} particle{'' if round(n) == 1 else 's'})" if 0 < n < FEW_PARTICLES else ""
    capped = ""
    if e.capped_at is not None:
        capped = f", the top of the bank ({e.capped_at:.2f} m)" + (
            ", below the elevation asked: undecided, counted" if e.undecided else "")
    gauges = "".join(f", gauge {g} " + ("dry" if math.isnan(z) else f"{z:.2f} m")
                     for g, z in e.gauges.items())
    gauges += "".join(f", water x={k} " + ("dry" if math.isnan(z) else f"{z:.2f} m")
                      for k, z in e.water.items())
    stopped = ("" if e.stopped_at is None else
               f" (run stopped at t = {e.stopped_at:.4g} s, unsafe by then)")
    return (f"  water level {e.level:9.3f} m: the wave reaches {e.elevation:8.2f} m{capped}, "
            f"overtopping {e.overtopping:8.3g} m2/m{few}{gauges} -> "
            f"{'safe' if e.safe else 'UNSAFE'}{stopped}  ({e.job})")


def _emit(args, obj: dict) -> None:
    """A --json result: printed, or kept in args.collect (safe-level --vary)."""
    if getattr(args, "collect", None) is not None:
        args.collect.append(obj)
    else:
        print(json.dumps(obj, indent=2))


MAX_SEARCHES = 50  # safe-level --vary: searches in one command


def cmd_safe_level(args) -> int:
    """safe-level; with --vary, one search for each value (each combination)
    of other parameters, then a table of the answers."""
    if not args.vary:
        return _safe_level(args)
    import copy
    import hashlib
    import re

    varied = [parse_vary(v) for v in args.vary]
    names = [n for n, _ in varied]
    if any(_path(n) == "site.water_level" for n in names):
        raise ValueError("--vary: the filling level is what safe-level searches (--between); "
                         "vary something else, e.g. slide.volume")
    grid = list(itertools.product(*[vals for _, vals in varied]))
    if len(grid) > MAX_SEARCHES:
        raise ValueError(f"--vary: the values make {len(grid)} searches, at most "
                         f"{MAX_SEARCHES} in one command (split them)")
    sid = args.name or f"safe-{uuid.uuid4().hex[:8]}"
    collected, codes, rows = [], [], []
    for combo in grid:
        sub = copy.copy(args)
        sub.vary, sub.collect = None, collected
        sub.set = list(args.set or []) + [f"{n}={v:.17g}" for n, v in zip(names, combo)]
        # Its name (the jobs' label and request ids) and directory: the values,
        # or a digest of them where they would not fit.
        tag = re.sub(r"[^A-Za-z0-9._-]", "", "-".join(f"{n}{v:g}" for n, v in zip(names, combo)))
        sub.name = f"{sid}-{tag}"
        if len(sub.name) > 40:
            sub.name = f"{sid[:31]}-{hashlib.sha1(tag.encode()).hexdigest()[:8]}"
        sub.out = str(Path(args.out) / tag) if args.out else None
        if not args.json:
            print("== " + ", ".join(f"{n}={v:g}" for n, v in zip(names, combo)), flush=True)
        before = len(collected)
        codes.append(_safe_level(sub))
        rows.append((combo, collected[before] if len(collected) > before else None))
    if args.dry_run:
        if args.json:
            print(json.dumps({"search": sid, "plans": [dict(zip(names, combo), plan=f)
                                                       for combo, f in rows]}, indent=2))
        return max(codes)

    def cell(f, key):
        return None if f is None else f.get(key)

    table = []
    for combo, f in rows:
        conf = cell(f, "confirmation")
        table.append(dict(zip(names, combo), safe_level=cell(f, "safe_level"),
                          unsafe_level=cell(f, "unsafe_level"),
                          runs=None if f is None else len(f["evaluations"]),
                          monotone=cell(f, "monotone"),
                          confirmed=None if not conf else conf["safe"],
                          search=cell(f, "search")))
    if args.out:
        path = Path(args.out) / "safe-levels.csv"
        with open(path, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(table[0].keys()))
            w.writeheader()
            for t in table:
                w.writerow({k: ("" if v is None else v) for k, v in t.items()})
    if args.json:
        print(json.dumps({"search": sid, "table": table,
                          "searches": [dict(zip(names, combo), result=f) for combo, f in rows]},
                         indent=2))
        return max(codes)
    print(f"highest safe water level by {', '.join(names)} ({_limits_text(args)}):")
    for t in table:
        if t["runs"] is None:
            what = "no answer (the search stopped: above)"
        elif t["safe_level"] is None:
            what = "no safe level"
        elif t["unsafe_level"] is None:
            what = f"{t['safe_level']:.3f} m (the whole range)"
        else:
            what = f"{t['safe_level']:.3f} m (unsafe at {t['unsafe_level']:.3f} m)"
        conf = {True: ", confirmed", False: ", NOT confirmed", None: ""}[t["confirmed"]]
        print("  " + ", ".join(f"{n}={t[n]:g}" for n in names) + f": {what}{conf}")
    if args.out:
        print(f"table {Path(args.out) / 'safe-levels.csv'}")
    return max(codes)


def _safe_level(args) -> int:
    """One search (cmd_safe_level). With `args.collect` (a list, --vary) its
    result goes there, and with --json not to stdout."""
    from slidewave.safety import (Evaluation, bank_tops, check_search, gauge_maxima,
                                  gauges_over_limits, highest_safe_level, judge,
                                  parse_gauge_limits, parse_water_limits, reached_elevation,
                                  stop_limits, water_maxima)
    from slidewave.scenario import drop_stop_limits, set_path

    base = _load_case(args)
    if "site" not in base:
        raise ValueError(f"{args.case}: safe-level varies site.water_level; the case has no site")
    if not (base.get("probes", {}).get("runup")):
        raise ValueError(f"{args.case}: safe-level needs a run-up probe (probes.runup)")
    lo, sep, hi = args.between.partition(":")
    if not sep:
        raise ValueError(f"--between {args.between}: expected LO:HI (filling levels, m)")
    try:
        lo, hi = float(lo), float(hi)
    except ValueError:
        raise ValueError(f"--between {args.between}: LO and HI must be numbers (m)") from None
    if args.max_elevation is not None and not math.isfinite(args.max_elevation):
        raise ValueError(f"--max-elevation {args.max_elevation}: must be a finite elevation (m)")
    args.gauge_limits = parse_gauge_limits(args.gauge_below,
                                           _scenario_names(base.get("probes", {}), "gauges",
                                                           "gauge"))
    args.water_limits = parse_water_limits(args.water_below, _ground_ends(base))
    if (args.max_elevation is None and not args.gauge_limits and not args.water_limits
            and not args.no_overtopping):
        raise ValueError("safe-level: say what is safe: --max-elevation Z (on the run-up bank), "
                         "--gauge-below NAME=Z, --water-below X1:X2=Z or --no-overtopping")
    # Before anything is printed or submitted:
    check_search(lo, hi, args.tolerance, args.grid, args.parallel or 1)
    out_dir = Path(args.out) if args.out else None
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)  # an unwritable place fails before any run
    c = _client(args)
    search_id = args.name or f"safe-{uuid.uuid4().hex[:8]}"

    base_dx = float(base.get("numerics", {}).get("dx", 0.0))
    confirm_dx = args.confirm_dx
    if confirm_dx is not None and not (0.0 < confirm_dx < base_dx):
        raise ValueError(f"--confirm-dx {confirm_dx:g}: must be a spacing below the case's "
                         f"numerics.dx ({base_dx:g} m), in m")

    # Each run ends once it shows its level unsafe (probes.stop_when; the
    # case's own stop limits give way to these), unless --full-runs. The
    # limits of each run are its scenario's (a bank's top less half its dx).
    def limits_of(sc: dict):
        return stop_limits(sc, args.max_elevation, args.gauge_limits, args.water_limits,
                           args.no_overtopping)

    stop_when = None if args.full_runs else limits_of(base)

    def scenario_at(level: float, dx: float | None = None, stop: bool = True) -> dict:
        sc = drop_stop_limits(json.loads(json.dumps(base)))
        set_path(sc, "site.water_level", level)
        sc["name"] = f"{base.get('name', 'case')}-level{level:.6g}"
        if dx is not None:  # the confirmation run (--confirm-dx)
            set_path(sc, "numerics.dx", dx)
            sc["name"] += f"-dx{dx:g}"
        if stop and stop_when:
            sc.setdefault("probes", {})["stop_when"] = limits_of(sc)
        return sc

    class LevelRefused(Exception):
        """A level of the search the server refuses as a scenario."""

    def check_level(level: float, dx: float | None = None):
        """The server's Validation of the scenario at `level` (and spacing
        `dx`); LevelRefused naming the level and each violation if it is not
        valid."""
        v = c.validate(scenario_at(level, dx))
        if not v.valid:
            at = f"water_level={level:.6g}" + (f", --confirm-dx {dx:g}" if dx is not None else "")
            raise LevelRefused("\n".join(f"  {at}: {f}: {why}" for f, why in v.violations))
        return v

    def check_confirmation():
        """The confirmation run checked at both ends of the range, before the
        search: a spacing the server refuses (too many particles, a slide
        layer the finer lattice cannot match) stops it before any run."""
        if confirm_dx is None:
            return []
        refused, checked = [], []
        for level in (lo, hi):
            try:
                checked.append((level, check_level(level, confirm_dx)))
            except LevelRefused as e:
                refused.append(str(e))
        if refused:
            raise LevelRefused("\n".join(refused))
        return checked

    def evaluate(levels: list[float]) -> list[Evaluation]:
        # Every level of the batch is checked before any is submitted (a level
        # above a rim, a slide layer the lattice at that level cannot match):
        # the search stops naming the level and what is wrong, with none of the
        # batch left running. Before 2026-12-23 (third session) it stopped at
        # the submission with the server's message alone.
        refused = []
        for level in levels:
            try:
                check_level(level)
            except LevelRefused as e:
                refused.append(str(e))
        if refused:
            raise LevelRefused("\n".join(refused))
        return run_levels(levels)

    feeder = _QueueFeeder(c, _say_on_stderr)

    def run_levels(levels: list[float], dx: float | None = None,
                   stop: bool = True) -> list[Evaluation]:
        # All at once: a server with several slots runs them side by side
        # (as queued ones start, beyond the server's queue limit per client).
        runs = []
        stop = stop and stop_when is not None
        for level in levels:
            sc = scenario_at(level, dx, stop)
            tag = "-e" if stop else ""  # a run that may stop early is another request
            rid = (f"{search_id}{tag}-{level:.9g}" if dx is None else
                   f"{search_id}{tag}-dx{dx:g}-{level:.9g}")[:64].replace("+", "")
            job = feeder.submit(sc, request_id=rid, labels={"safe-level": search_id})
            job = _finished_if_cancelled(feeder, job, sc, rid, {"safe-level": search_id},
                                         lambda line: None if args.json else print(line, flush=True))
            runs.append((level, sc, job, float(sc["numerics"]["duration"])))
        bar = Bar(sum(r[3] for r in runs), f"{len(levels)} run{'s' if len(levels) > 1 else ''}",
                  enabled=not args.no_progress)
        told = _reconnecting(bar.say)
        out, done = [], 0.0
        with _say_runs_waiting(c, f"safe-level={search_id}", bar.say):
            for level, sc, job, duration in runs:
                job = c.wait(job.id, progress=lambda p: bar.update_to(done + p.simulated_time),
                             on_reconnect=told)
                done += duration
                bar.update_to(done)
                if job.state != "SUCCEEDED":
                    bar.close()
                    raise RuntimeError(f"the run at water_level {level:.6g} m ({job.id}) ended "
                                       f"{job.state}: {job.failure_reason}")
                s = job.summary
                elevation = reached_elevation(s, sc)
                over = s.overtopping_ever()  # what passed a crest at any time
                spacing = float(sc["numerics"]["dx"])
                ru = float(s.max_runup[0]) if len(s.max_runup) else -math.inf
                gauges = gauge_maxima(s, args.gauge_limits)
                try:
                    water = water_maxima(s, args.water_limits)
                except RuntimeError:
                    bar.close()
                    raise
                over_points = bool(gauges_over_limits(gauges, args.gauge_limits)) or any(
                    water[k] > z for k, (_, _, z) in args.water_limits.items())
                safe, capped_at, undecided = judge(
                    elevation, over, ru, bank_tops(sc)[0], spacing, args.max_elevation,
                    args.no_overtopping, over_points)
                out.append(Evaluation(level, elevation, over, safe, job.id, job.state,
                                      round(over / (spacing * spacing), 3), capped_at, undecided,
                                      gauges, water,
                                      s.simulated_time if s.stopped else None))
        bar.close()
        # A run its stop limit ended is unsafe by `judge` (stop_limits); one
        # judged safe all the same (the server read a column at a stretch's
        # edge that the client's reading of the envelope leaves out) runs
        # again whole, so that no answer rests on part of a run.
        def say(e):
            if not args.json:
                print(_level_line(e), flush=True)

        def again_whole(levels):
            if not args.json:
                print(f"  {len(levels)} run{'s' if len(levels) > 1 else ''} stopped by a limit "
                      "but judged safe: run again whole", flush=True)
            return run_levels(levels, dx, stop=False)

        return _whole_where_stopped_but_safe(out, say, again_whole)

    if args.dry_run:
        # The grid's levels checked by the server, and the most runs the search takes.
        from slidewave.safety import grid_levels, refinement_at_most

        levels = grid_levels(lo, hi, args.grid)
        checked, refused = [], []
        for lv in levels:
            try:
                checked.append((lv, check_level(lv)))
            except LevelRefused as e:
                refused.append(str(e))
        try:
            confirming = check_confirmation()
        except LevelRefused as e:
            refused.append(str(e))
        if refused:
            print("slidewave safe-level: the server refuses the scenario at these levels:\n"
                  + "\n".join(refused), file=sys.stderr)
            return EXIT_INPUT
        info = _server_info_or_none(c)
        per_round, per_round_why = _levels_per_round(args, info)
        more, rounds = refinement_at_most(lo, hi, args.grid, args.tolerance, per_round)
        total = sum(v.fluid_particles * v.estimated_steps for _, v in checked)
        plan = {"search": search_id, "grid": [{"water_level": lv, "fluid_particles": v.fluid_particles,
                                               "estimated_steps": v.estimated_steps}
                                              for lv, v in checked],
                "bisection_runs_at_most": more, "levels_per_round": per_round,
                "rounds_at_most": rounds, "grid_particle_steps_at_least": total}
        if confirming:  # the larger of the two ends: the finer run costs at most this
            lv, v = max(confirming, key=lambda x: x[1].fluid_particles * x[1].estimated_steps)
            plan["confirmation"] = {"dx": confirm_dx, "fluid_particles_at_most": v.fluid_particles,
                                    "estimated_steps": v.estimated_steps}
        plan["server"] = None if info is None else _server_now(info)
        if args.json:
            _emit(args, dict(plan, search=search_id))
        else:
            how = (f"bisection to {args.tolerance:g} m" if per_round == 1 else
                   f"in at most {plan['rounds_at_most']} rounds of up to {per_round} levels side "
                   f"by side, to {args.tolerance:g} m ({per_round_why})")
            print(f"{search_id}: dry run, nothing submitted: {len(levels)} levels first, all valid, "
                  f"then at most {more} more ({how})")
            for lv, v in checked:
                print(f"  water level {lv:10.3f} m: {v.fluid_particles} particles, at least "
                      f"{v.estimated_steps} steps")
            print(f"the first pass: at least {total:.3g} particle-steps")
            if confirming:
                cf = plan["confirmation"]
                print(f"then one run at the answer with dx = {confirm_dx:g} m: at most "
                      f"{cf['fluid_particles_at_most']} particles, at least {cf['estimated_steps']} "
                      f"steps ({cf['fluid_particles_at_most'] * cf['estimated_steps']:.3g} "
                      "particle-steps)")
            if info is not None:
                print(_server_now_text(info))
        return EXIT_OK
    if not args.json:
        print(f"{search_id}: highest water level in [{lo}, {hi}] m with {_limits_text(args)}, "
              f"to {args.tolerance:g} m", flush=True)
    confirmation = None
    per_round, per_round_why = _levels_per_round(args, _server_info_or_none(c))

    def on_round(n: int, levels: list[float]) -> None:
        if not args.json and per_round > 1:
            print(f"round {n}: {len(levels)} level{'s' if len(levels) != 1 else ''} side by side "
                  f"({per_round_why})", flush=True)

    try:
        check_confirmation()
        r = highest_safe_level(evaluate, lo, hi, args.tolerance, args.max_elevation, args.grid,
                               per_round, on_round)
        if confirm_dx is not None and r.safe_level is not None:
            if not args.json:
                print(f"confirming {r.safe_level:.3f} m at dx = {confirm_dx:g} m (the search ran "
                      f"at {base_dx:g} m):", flush=True)
            (confirmation,) = run_levels([r.safe_level], confirm_dx)
    except LevelRefused as e:
        print(f"slidewave safe-level: the server refuses the scenario at these levels; the "
              f"search stopped, no run of them was submitted:\n{e}", file=sys.stderr)
        return EXIT_INPUT
    except RuntimeError as e:
        print(f"slidewave: {e}", file=sys.stderr)
        return EXIT_JOB_FAILED
    files = {}
    if out_dir is not None:
        runs = [e.job for e in r.evaluations] + ([confirmation.job] if confirmation else [])
        builds = sorted({b for b in (c.get(j).summary.build for j in runs if j) if b})
        files = _write_safe_level(r, out_dir, search_id, args,
                                  _safe_level_report(r, search_id, args, base, confirmation,
                                                     confirm_dx, builds))
    result = dict(r.to_dict(), search=search_id, **files)
    if confirmation is not None:
        result["confirmation"] = dict(confirmation.to_dict(), dx=confirm_dx)
    if args.json or getattr(args, "collect", None) is not None:  # --vary's table: these
        _emit(args, result)
    if not args.json:
        if r.safe_level is None:
            first = min(r.evaluations, key=lambda e: e.level)
            why = []
            if args.max_elevation is not None and first.elevation > args.max_elevation:
                why.append(f"the wave reaches {first.elevation:.2f} m")
            why += _over_text(args, first)
            if first.undecided:
                why.append(f"the wave reaches the top of the bank ({first.capped_at:.2f} m), which "
                           f"ends below {args.max_elevation:g} m: the run cannot show it stays "
                           "under (let site.ground rise above it to decide)")
            if args.no_overtopping and first.overtopping > 0.0:
                why.append(f"{first.overtopping:.3g} m2/m pass the crest probes")
            print(f"no safe level: already at {first.level:g} m " + " and ".join(why))
        elif r.unsafe_level is None:
            print(f"the whole range is safe: at {r.hi:g} m the wave reaches "
                  f"{r.evaluations[-1].elevation:.2f} m")
        else:
            print(f"highest safe water level: {r.safe_level:.3f} m "
                  f"(unsafe at {r.unsafe_level:.3f} m; {len(r.evaluations)} runs"
                  + (f", {r.rounds} round{'s' if r.rounds != 1 else ''} after the first pass"
                     if r.per_round > 1 else "")
                  + ")")
        thin, first_over = _thin_overtopping(r.evaluations)
        if thin:
            print(f"note: at {_levels_text(thin)}"
                  f" m the overtopping is under {FEW_PARTICLES} particles: a tongue or spray too "
                  "thin for the run-up probe, which reads only water with neighbours; a finer "
                  "dx tells whether it is real", file=sys.stderr)
        if first_over:
            print(f"note: at {_levels_text(first_over)} m the run stopped, unsafe, with under "
                  f"{FEW_PARTICLES} particles past a crest by then: --full-runs says how much "
                  "passes, a finer dx whether a tongue that thin is real", file=sys.stderr)
        for kind, path in files.items():
            print(f"{kind:5} {path}")
        if not r.monotone:
            print("warning: a safe level lies above an unsafe one among the runs: the run-up does "
                  "not grow steadily with the filling here; the answer is the highest safe level "
                  "below the lowest unsafe one", file=sys.stderr)
        if confirmation is not None:
            if confirmation.safe:
                print(f"confirmed at dx = {confirm_dx:g} m: the wave reaches "
                      f"{confirmation.elevation:.2f} m at {r.safe_level:.3f} m"
                      + (f" ({args.max_elevation - confirmation.elevation:.2f} m below the limit)"
                         if args.max_elevation is not None else ""))
            else:
                print(f"NOT confirmed at dx = {confirm_dx:g} m: at {r.safe_level:.3f} m the wave "
                      f"{_reaches(confirmation)}"
                      + (f" and {confirmation.overtopping:.3g} m2/m pass the crest probes"
                         if args.no_overtopping and confirmation.overtopping > 0 else "")
                      + "".join(f", {t}" for t in _over_text(args, confirmation))
                      + f": the answer depends on the resolution; search again at the finer "
                      f"spacing, e.g. --set numerics.dx={confirm_dx:g} --between "
                      f"{lo:g}:{r.safe_level:.6g}")
        elif confirm_dx is not None:
            print("nothing to confirm (no safe level)")
    if confirmation is not None and not confirmation.safe:
        return EXIT_UNCONFIRMED
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--server", default=os.environ.get("SLIDEWAVE_SERVER", "127.0.0.1:50051"),
                        help="server address (default: $SLIDEWAVE_SERVER or 127.0.0.1:50051)")
    common.add_argument("--token", default=None, help="bearer token (default: $SLIDEWAVE_TOKEN)")
    common.add_argument("--tls", metavar="CA.pem", default=None,
                        help="use TLS, trusting this certificate (or CA)")
    common.add_argument("--json", action="store_true", help="machine-readable output on stdout")
    common.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")

    ap = argparse.ArgumentParser(prog="slidewave", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    from slidewave import __version__ as client_version
    ap.add_argument("--version", action="version", version=f"slidewave {client_version} (the "
                    "client; `slidewave info` names the server's build)")
    sub = ap.add_subparsers(dest="cmd", required=True)

    def add(name, fn, help_):
        p = sub.add_parser(name, parents=[common], help=help_, description=help_)
        p.set_defaults(fn=fn)
        return p

    def case_args(p):
        p.add_argument("case", help="case file (proto3 JSON of slidewave.v1.Scenario)")
        p.add_argument("--set", action="append", metavar="PATH=VALUE",
                       help="override a field, e.g. site.water_level=795 or "
                            "landslides[0].layer.volume=2e6 (short: water_level, slide.volume, "
                            "slide.width, dx, duration); repeatable")
        p.add_argument("--section", action="append", metavar="SURVEY.csv",
                       help="a surveyed cross-section (as for slidewave ground); --set section=K "
                            "puts the case on the K-th (from 0), --vary section=0:N-1:1 on each; "
                            "repeatable")

    p = add("submit", cmd_submit, "queue a scenario; with --watch follow it to the end")
    case_args(p)
    p.add_argument("--watch", action="store_true", help="follow the job with a progress bar")
    p.add_argument("--events", action="store_true", help="with --watch: print every event")
    p.add_argument("--label", action="append", metavar="KEY=VALUE", help="job label; repeatable")
    p.add_argument("--priority", type=int, default=0, help="higher runs first, [-100, 100]")
    p.add_argument("--request-id", help="idempotency key (default: random)")
    p.add_argument("--continue", dest="continue_job", metavar="JOB",
                   help="run the finished job JOB on to this case's longer numerics.duration "
                        "(the case must otherwise be JOB's, e.g. --set numerics.duration=90); "
                        "the new job starts from JOB's result, JOB is left as it is")
    p = add("validate", cmd_validate, "check a scenario on the server without running it")
    case_args(p)
    p = add("preview", cmd_preview, "draw a site case as given, before anything runs (no "
            "server): the ground, the filling level, banks, slides, gauges and crests")
    case_args(p)
    p.add_argument("--out", metavar="FILE.png", help="default: CASE.png in this directory")
    p = add("ground", cmd_ground, "the case on a surveyed ground profile, its slide cut out "
            "along a failure surface (no server): SURVEY has x, z per line (CSV; a header and # "
            "comments skipped); each site bank keeps its x range on the new points unless "
            "--bank gives it one")
    p.add_argument("case", help="case file with a site (proto3 JSON of slidewave.v1.Scenario)")
    p.add_argument("survey", nargs="?",
                   help="the profile: x, z (m) per line, left to right across the valley "
                        "(default: the case's own ground, with --failure-surface)")
    p.add_argument("--failure-surface", metavar="SURFACE.csv",
                   help="the slide's sliding surface (x, z per line, left to right, below the "
                        "ground, its ends on it): the slide becomes the polygon between the "
                        "ground and it, and the ground follows it there")
    p.add_argument("--slide", type=int, default=0, metavar="K",
                   help="with --failure-surface: the landslide it cuts (its material is kept; "
                        "default 0)")
    p.add_argument("--bank", action="append", metavar="NAME=X0:X1",
                   help="the bank NAME runs from the point nearest x = X0 to the one nearest "
                        "X1 (a new name adds a bank); repeatable")
    p.add_argument("--simplify", type=float, metavar="TOL",
                   help="drop points while every point dropped stays within TOL m of the "
                        "profile kept (Douglas-Peucker; the server takes at most 10000 points)")
    p.add_argument("--out", metavar="NEW.json", help="write the case there (default: stdout)")
    p = add("watch", cmd_watch, "follow a job: progress bar, or every event with --events/--json")
    p.add_argument("job")
    p.add_argument("--from-seq", type=int, default=0, help="start at this event number")
    p.add_argument("--events", action="store_true", help="print every event")
    p = add("status", cmd_status, "one job's state and summary")
    p.add_argument("job")
    p = add("info", cmd_info, "the server: build, where and how many jobs it runs, its queue, "
            "free space and limits, and whom it takes you for")
    p.add_argument("--wait", type=float, default=0.0, metavar="S",
                   help="wait up to S seconds for the server to answer (e.g. in CI, after "
                        "starting it); exit 3 if it does not")
    p = add("list", cmd_list, "your jobs as a table")
    p.add_argument("--state", choices=["QUEUED", "RUNNING", "SUCCEEDED", "FAILED", "CANCELLED"])
    p.add_argument("--label", metavar="KEY=VALUE")
    p.add_argument("--last", type=int, metavar="N", help="only the newest N (after --state, --label)")
    p = add("cancel", cmd_cancel, "cancel a job (keeps its partial results), or with --label "
            "every queued or running job of a sweep or search")
    p.add_argument("job", nargs="?")
    p.add_argument("--label", metavar="KEY=VALUE",
                   help="instead of JOB: every queued or running job with this label, e.g. "
                        "sweep=NAME or safe-level=NAME")
    p = add("continue", cmd_continue,
            "run a CANCELLED job on from where it stopped, to its end or --duration (also a job "
            "a stop limit ended, probes.stop_when, which then runs without it); or a finished "
            "one on to a longer --duration (a new job, from the server's copy of the scenario: "
            "no case file needed)")
    p.add_argument("job")
    p.add_argument("--duration", type=float, metavar="S",
                   help="numerics.duration of the new job, s (default: the job's own, which "
                        "finishes a cancelled or stopped job)")
    p.add_argument("--watch", action="store_true", help="follow the new job with a progress bar")
    p.add_argument("--events", action="store_true", help="with --watch: print every event")
    p.add_argument("--label", action="append", metavar="KEY=VALUE",
                   help="job label, over those of JOB, which the new job keeps; repeatable")
    p.add_argument("--priority", type=int, default=0, help="higher runs first, [-100, 100]")
    p.add_argument("--request-id", help="idempotency key (default: random)")
    p = add("scenario", cmd_scenario, "the scenario a job runs, as a case file")
    p.add_argument("job")
    p.add_argument("--out", metavar="FILE", help="write it to FILE instead of printing it")
    p = add("delete", cmd_delete, "remove a finished job and its results, or with --label "
            "every finished job of a sweep or search")
    p.add_argument("job", nargs="?")
    p.add_argument("--label", metavar="KEY=VALUE",
                   help="instead of JOB: every finished job with this label (frees their disk)")
    p = add("download", cmd_download, "the job's HDF5 result, checksum verified, and the XDMF "
            "file beside it through which ParaView reads its snapshots")
    p.add_argument("job")
    p.add_argument("--out", metavar="FILE", help="default: JOB.h5; a directory gets JOB.h5 in it, "
                   "missing parent directories are made; FILE.xdmf is written beside it")
    p = add("plot", cmd_plot, "run-up curve, the highest water surface (a finished job), "
            "rigid-body trajectories (if any) and four snapshots as PNG files")
    p.add_argument("job")
    p.add_argument("--out", metavar="DIR", help="default: JOB-plots/")
    p.add_argument("--colour", choices=["material", "speed"], default="material")
    p = add("render", cmd_render, "snapshots as PNG frames, terrain drawn")
    p.add_argument("job")
    p.add_argument("--out", metavar="DIR", required=True)
    p.add_argument("--colour", choices=["material", "speed"], default="material")
    p.add_argument("--every", type=int, default=1, metavar="N", help="every N-th snapshot")
    p = add("sweep", cmd_sweep, "run a grid of scenarios; CSV table and run-up plot")
    case_args(p)
    p.add_argument("--vary", action="append", required=True, metavar="NAME=A:B:STEP|V1,V2",
                   help="a parameter and its values, e.g. water_level=780:800:5; repeatable")
    p.add_argument("--out", metavar="DIR", help="for sweep.csv and sweep.png (default: the sweep id)")
    p.add_argument("--water-at", action="append", metavar="X1:X2",
                   help="a column 'water x=X1:X2' in sweep.csv and sweep.md: the highest the "
                        "water's surface reached over the run anywhere from x = X1 to X2 (X: in "
                        "the column holding X), from the job's envelope; empty where dry "
                        "(repeatable; a site case)")
    p.add_argument("--name", help="sweep id, also the jobs' 'sweep' label; rerunning with the "
                                  "same id reuses the runs that ended and finishes the "
                                  "cancelled ones (default: random)")
    p.add_argument("--dry-run", action="store_true",
                   help="check every run with the server and print the plan (particles and "
                        "the fewest steps of each run); submit nothing")
    p = add("safe-level", cmd_safe_level,
            "the highest filling level whose wave stays at or below an elevation (grid, then "
            "bisection, or rounds of --parallel levels)")
    case_args(p)
    p.add_argument("--between", required=True, metavar="LO:HI",
                   help="range of site.water_level to search, m a.s.l.")
    p.add_argument("--max-elevation", type=float, metavar="Z",
                   help="the wave must not reach above Z on the run-up bank (e.g. the crest "
                        "minus the freeboard), m a.s.l.")
    p.add_argument("--gauge-below", action="append", metavar="NAME=Z",
                   help="also unsafe where the water's surface at gauge NAME (probes.gauges) "
                        "rises above Z m a.s.l.: a road, a house, a bridge deck (repeatable). "
                        "At least one of --max-elevation, --gauge-below, --water-below, "
                        "--no-overtopping")
    p.add_argument("--water-below", action="append", metavar="X1:X2=Z",
                   help="also unsafe where the water's highest surface over the run (the job's "
                        "envelope, per column of dx) rises above Z m a.s.l. anywhere from x = X1 "
                        "to X2 (X=Z: in the column holding X): a village or a road along the "
                        "section, no gauge needed in the case (repeatable)")
    p.add_argument("--tolerance", type=float, default=1.0, metavar="M",
                   help="stop when the safe and unsafe levels are this close (default 1 m)")
    p.add_argument("--grid", type=int, default=5, metavar="N",
                   help="levels of the first, coarse pass, ends included (default 5); they "
                        "show whether the run-up grows with the filling")
    p.add_argument("--parallel", type=int, default=None, metavar="K",
                   help="after the first pass, rounds of up to K levels run side by side, each "
                        "cutting the bracket into K + 1 parts (1: bisection; at most 32). Default: "
                        "the server's slots, the jobs it runs at once (1 by default)")
    p.add_argument("--dry-run", action="store_true",
                   help="check the first pass's levels with the server and print the plan (their "
                        "particles and fewest steps, the most runs and rounds after); submit "
                        "nothing")
    p.add_argument("--no-overtopping", action="store_true",
                   help="also unsafe if any water passes a crest probe (at any time: its "
                        "largest overtopping over the run)")
    p.add_argument("--full-runs", action="store_true",
                   help="run every level its whole duration. By default a run ends at the first "
                        "sample that shows its level unsafe (the wave above --max-elevation, or at "
                        "the top of a bank that ends below it, a gauge or the water above its "
                        "limit, with --no-overtopping the first water past a crest: maxima that "
                        "only grow; the case's probes.stop_when gives way to these), and its "
                        "line says when")
    p.add_argument("--name", help="search id, also the jobs' 'safe-level' label; rerunning with "
                                  "the same id reuses the finished runs and finishes the "
                                  "cancelled ones (default: random)")
    p.add_argument("--out", metavar="DIR",
                   help="also write safe-level.csv (every run), safe-level.png (elevation "
                        "reached against filling level, the limit and the answer) and "
                        "safe-level.md (the search as a record: question, answer, runs, "
                        "caveats, build) here")
    p.add_argument("--vary", action="append", metavar="NAME=A:B:STEP|V1,V2",
                   help="one search for each value of another parameter, e.g. "
                        "slide.volume=1e6,2e6,3e6 (repeatable: each combination), and a table "
                        "of the answers (DIR/safe-levels.csv with --out, a search's files in "
                        "DIR/<value>/)")
    p.add_argument("--confirm-dx", type=float, metavar="DX",
                   help="then run the answer again at this finer spacing (m, below the case's "
                        "numerics.dx) and say whether it is still safe; exit 8 if not (the "
                        "run-up grows as dx falls: docs/validation.md)")
    p = add("run", cmd_run, "submit a case, stream its events, print the summary (--json: "
            "JSON lines, the events, then the job)")
    case_args(p)
    p.add_argument("--download", metavar="FILE", help="save the HDF5 result here")
    p.add_argument("--report", metavar="DIR",
                   help="and write the run as a record for the file there (slidewave report; "
                        "the result goes there too without --download)")
    p.add_argument("--quiet", action="store_true", help="state changes only")
    p = sub.add_parser("summary", help="summarise a result file (no server needed)")
    p.add_argument("file")
    p.add_argument("--martin-moyce", metavar="A", type=float,
                   help="compare the front with Martin & Moyce (1952) and Koshizuka & Oka's (1996) MPS "
                        "computation for a column of width A (m)")
    p.set_defaults(fn=None)
    def on_a_result(name, fn, help_, description):  # a command on a result file, no server
        p = sub.add_parser(name, help=help_, description=description)
        p.add_argument("file", metavar="RESULT.h5")
        p.add_argument("--json", action="store_true", help="machine-readable output on stdout")
        p.set_defaults(fn=fn)
        return p

    on_a_result("xdmf", cmd_xdmf,
                "(re)write the XDMF file beside a result file, through which ParaView reads its "
                "snapshots (after a rename; no server)",
                "Writes RESULT.xdmf beside RESULT.h5, as slidewave-run writes it: ParaView opens "
                "it and reads the snapshots as a time series. The XDMF file points into the HDF5 "
                "file by its name, so a renamed or moved result needs a new one.")
    p = on_a_result("series", cmd_series,
                    "a result's probe time series as a CSV table (no server)",
                    "Writes the probe time series of a result file as CSV, one row per sample: "
                    "time_s, step, dt_s, front_m, 'gauge NAME m' per gauge (empty where dry), "
                    "'runup NAME m' per run-up probe (above its still water; empty while the "
                    "bank is dry), 'overtopping NAME m2/m' per crest, 'kinetic_energy NAME J/m', "
                    "then 'potential_energy', 'internal_energy', 'reset_energy', 'wall_work', "
                    "'removed_energy' and 'removed_potential_energy' (each 'NAME J/m') per "
                    "material (the energy budget; a column is empty where the file was written "
                    "before it), per rigid body 'body NAME x m', 'z m', 'angle rad', 'vx m/s', "
                    "'vz m/s', 'omega rad/s', 'kinetic_energy J/m' and 'contact_work J/m', "
                    "then removed. Numbers are the file's doubles to the bit.")
    p.add_argument("--out", metavar="FILE.csv", help="default: RESULT.csv beside the result")
    p = sub.add_parser(
        "report", parents=[common], help="one result as a record for the file: a Markdown "
        "report with its summary and pictures (a file: no server; or a job that succeeded)",
        description="Writes DIR/report.md: what ran (the scenario's site, slides and "
                    "resolution, the build), what it found (slidewave summary), the run-up "
                    "curve, the envelope over the ground, the bodies' motion where there are "
                    "any, four snapshots, and DIR/scenario.json, the case that runs it again. "
                    "JOB for RESULT.h5: a job that succeeded, its result downloaded into DIR "
                    "first (DIR/JOB.h5).")
    p.add_argument("file", metavar="RESULT.h5|JOB")
    p.set_defaults(fn=cmd_report)
    p.add_argument("--out", required=True, metavar="DIR", help="the report's directory")
    p = sub.add_parser(
        "envelope", parents=[common], help="the highest the water's surface reached along the "
        "section, at any x, of one result or several (a file: no server) or of finished jobs",
        description="Reads result files' envelopes (or a finished job's, JOB for RESULT.h5: its "
                    "summary's, from the server): per column of width dx, the highest top of "
                    "a particle of the site's water (every fluid without a site) with at least "
                    "two fluid neighbours, at any probe sample, and when it was first reached. "
                    "Prints each result's highest column and wet stretch, and with --at X the "
                    "reading at X with the ground's elevation before the event and the water's "
                    "depth over it (a road, a house, the dam's crest: any point, after the run). "
                    "Several results (the same site at other fillings) are compared in one "
                    "--plot. Results written before 2026-12-24 have no envelope (exit 2).")
    p.add_argument("files", nargs="+", metavar="RESULT.h5|JOB",
                   help="result files or job ids (a finished job's envelope from the server); "
                        "--json: several give {\"results\": [...]}")
    p.set_defaults(fn=cmd_envelope)
    p.add_argument("--at", type=float, action="append", metavar="X",
                   help="the reading at this x, m (repeatable)")
    p.add_argument("--out", metavar="FILE.csv",
                   help="every column as CSV: x, elevation, time (and ground, depth for a site); "
                        "one result only")
    p.add_argument("--plot", metavar="FILE.png",
                   help="the envelopes over the ground, as a figure")
    p = sub.add_parser(
        "impulse", help="Heller & Hager's empirical 2D impulse wave for a slide (no server)",
        description="The maximum wave of a slide entering still water by Heller & Hager's 2D "
                    "relations (2010; VAW manual 2009/2019): the screening estimate before an SPH "
                    "run. Warns when a parameter is outside the relations' experimental range.")
    p.add_argument("--speed", type=float, required=True, metavar="V_S",
                   help="slide impact velocity, m/s")
    p.add_argument("--thickness", type=float, required=True, metavar="S",
                   help="slide thickness at impact, m")
    p.add_argument("--area", type=float, metavar="A_S", help="slide cross-section, m2 (2D)")
    p.add_argument("--volume", type=float, metavar="V", help="bulk slide volume, m3 (with --width)")
    p.add_argument("--width", type=float, metavar="B", help="slide width, m (with --volume)")
    p.add_argument("--depth", type=float, required=True, metavar="H", help="still-water depth, m")
    p.add_argument("--angle", type=float, required=True, metavar="DEG",
                   help="slide impact angle to the horizontal, degrees")
    p.add_argument("--density", type=float, required=True, metavar="RHO_S",
                   help="bulk slide density, kg/m3")
    p.add_argument("--water-density", type=float, default=1000.0, metavar="RHO_W",
                   help="default 1000 kg/m3")
    p.add_argument("--at", type=float, action="append", metavar="X",
                   help="also the wave height X m from the impact point (X >= x_M); repeatable")
    p.add_argument("--json", action="store_true", help="machine-readable output on stdout")
    p.set_defaults(fn=cmd_impulse)
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.cmd == "summary":
        from slidewave.results import main as summary

        return summary([args.file] + (["--martin-moyce", str(args.martin_moyce)]
                                      if args.martin_moyce is not None else []),
                       prog="slidewave summary")
    from slidewave.errors import SlidewaveError

    try:
        return args.fn(args)
    except SlidewaveError as e:
        if getattr(args, "json", False):
            print(json.dumps({"error": e.code, "message": e.message,
                              "violations": [{"field": f, "description": d} for f, d in e.violations]}))
        print(f"slidewave: {e.code}: {e.message}", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt:
        print("slidewave: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # Whoever read stdout stopped (`slidewave scenario JOB | head`): not an
        # error of the input, nothing to say; stdout goes nowhere from here on
        # so that the interpreter's last flush does not complain either.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_PIPE
    except (OSError, ValueError, KeyError, TimeoutError) as e:
        print(f"slidewave: {e}", file=sys.stderr)
        return EXIT_INPUT


if __name__ == "__main__":
    sys.exit(main())
