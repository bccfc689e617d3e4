"""A client for slidewave-server (gRPC slidewave.v1.SimulationService).

    >>> from slidewave import Client, load_scenario
    >>> c = Client("127.0.0.1:50051")
    >>> job = c.submit(load_scenario("cases/pontesei.json"))
    >>> job = c.wait(job.id, progress=lambda p: print(f"{100 * p.fraction:.0f} %"))
    >>> series = c.runup(job.id)           # numpy time series
    >>> snap = c.snapshot(job.id, -1)      # numpy arrays by field

Every call returns dataclasses and numpy arrays (slidewave.types); server
errors raise slidewave.errors exceptions that keep the status code and the
field that was wrong. Stubs are generated from proto/ by scripts/setup into
slidewave/v1/.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
import uuid
from pathlib import Path
from typing import Callable, Iterator

import grpc
import numpy as np
from google.protobuf import json_format

from slidewave.errors import ChecksumMismatch, ServerUnavailable, from_rpc
from slidewave.scenario import as_message, load_scenario  # noqa: F401 (re-exported)
from slidewave.scenario import drop_stop_limits
from slidewave.types import (BodySeries, EnergySeries, Event, Job, Progress, RunupSeries,
                             ServerInfo, Validation, snapshots_in)
from slidewave.v1 import service_pb2, service_pb2_grpc

class _Restart(Exception):
    """A resumed download found another file (its size changed): from the start."""


class _Away:
    """The server going away as a retry loop sees it (watch, the calls that
    are safe to repeat, a download): after each failed try, `retry` sleeps
    before the next one (backoff to 5 s) or raises when the server has been
    away longer than `window`; `back` when it answers again."""

    def __init__(self, client: "Client", window: float, on_reconnect=None):
        self.client, self.window = client, window
        self.on_reconnect = on_reconnect if on_reconnect is not None else client.on_reconnect
        self.lost_at, self.tries = None, 0

    def back(self) -> None:
        self.lost_at, self.tries = None, 0
        self.client._reached = True

    def retry(self, e: grpc.RpcError, codes=(grpc.StatusCode.UNAVAILABLE,),
              new_loss: bool = False) -> None:
        if e.code() not in codes:
            raise from_rpc(e) from None
        now = time.monotonic()
        if self.lost_at is None or new_loss:
            self.lost_at, self.tries = now, 0
        window = self.window if self.client._reached else min(self.window, FIRST_CONTACT)
        if now - self.lost_at > window:
            raise from_rpc(e) from None
        self.tries += 1
        if self.on_reconnect is not None and self.client._reached:
            self.on_reconnect(f"{e.code().name}: {e.details()}", now - self.lost_at)
        time.sleep(min(0.25 * 2 ** self.tries, 5.0))


TERMINAL = {service_pb2.SUCCEEDED, service_pb2.FAILED, service_pb2.CANCELLED}
# How long watch() (and wait(), sweep, safe-level) keeps reconnecting to a
# server that went away (restarted, upgraded, the network down), s; and how
# long a stream must have been open for its loss to count as a new one.
RECONNECT_FOR = 300.0
STREAM_LIVED = 10.0
# The same for a client that has not reached the server yet (a mistyped
# address, a server not started): it says so soon.
FIRST_CONTACT = 10.0
SNAPSHOT_FIELDS = ("position", "velocity", "density", "pressure", "mass", "material", "kind", "id")


def state_name(state: int) -> str:
    return service_pb2.JobState.Name(state)


# While a call is open (a watch of a silent job: queued, pending in Slurm),
# the client pings the server after this many seconds without data and gives
# the connection up when no answer comes within KEEPALIVE_TIMEOUT: a
# connection a NAT or firewall dropped silently is then reconnected instead of
# waited on for ever. The server takes pings every 20 s or more (main.cpp).
KEEPALIVE = 60.0
KEEPALIVE_TIMEOUT = 20.0


class Client:
    """target: "host:port". token: a bearer token (the server's --tokens file).
    tls: None for a plain channel, True for TLS with the system's roots, or
    the path of a PEM file with the server's certificate (or its CA).
    keepalive: seconds of silence on an open call before a ping (KEEPALIVE)."""

    def __init__(self, target: str = "127.0.0.1:50051", token: str | None = None,
                 tls: bool | str | Path | None = None, keepalive: float = KEEPALIVE):
        options = [("grpc.keepalive_time_ms", int(keepalive * 1000)),
                   ("grpc.keepalive_timeout_ms", int(min(KEEPALIVE_TIMEOUT, keepalive) * 1000)),
                   ("grpc.keepalive_permit_without_calls", 0),
                   ("grpc.http2.max_pings_without_data", 0)]
        if tls:
            roots = Path(tls).read_bytes() if not isinstance(tls, bool) else None
            self.channel = grpc.secure_channel(target, grpc.ssl_channel_credentials(roots),
                                               options=options)
        else:
            self.channel = grpc.insecure_channel(target, options=options)
        self.target = target
        self.stub = service_pb2_grpc.SimulationServiceStub(self.channel)
        self._md = [("authorization", f"Bearer {token}")] if token else []
        # Once it has reached the server, a client rides out the server going
        # away for up to reconnect_for s: watch() and wait(), and the calls
        # that are safe to repeat (get, list, validate, submit with its
        # request id); on_reconnect(why, seconds_away) is told of each try.
        self.reconnect_for = RECONNECT_FOR
        self.on_reconnect: Callable[[str, float], None] | None = None
        self._reached = False

    def close(self) -> None:
        self.channel.close()

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _call(self, rpc, request, repeatable: bool = False):
        # Repeated only once the server has been reached: a server never
        # reached is an error at once.
        away = _Away(self, self.reconnect_for)
        while True:
            try:
                out = rpc(request, metadata=self._md)
                away.back()
                return out
            except grpc.RpcError as e:
                if not (repeatable and self._reached):
                    raise from_rpc(e) from None
                away.retry(e)

    def wait_ready(self, timeout: float = 30.0) -> None:
        """Blocks until the server answers, or raises ServerUnavailable."""
        try:
            grpc.channel_ready_future(self.channel).result(timeout=timeout)
        except grpc.FutureTimeoutError:
            raise ServerUnavailable("UNAVAILABLE", f"no answer from {self.target} in {timeout} s") from None

    # Jobs.
    def submit(self, scenario, request_id: str | None = None, labels: dict[str, str] | None = None,
               priority: int = 0, continue_job: str = "") -> Job:
        """Queues a scenario (a dict in case-file form, a path, or a message).
        Retrying with the same request_id returns the same job. continue_job:
        the id of a finished (SUCCEEDED or CANCELLED) job to run on to the
        longer numerics.duration of `scenario`, which must otherwise be that
        job's (a CANCELLED job's own duration finishes it); the new job starts
        from a copy of its result and its series and summary cover the whole
        run (the old job is left as it is). run_on() does it without the case."""
        req = service_pb2.SubmitJobRequest(scenario=as_message(scenario),
                                           request_id=request_id or uuid.uuid4().hex,
                                           labels=labels or {}, priority=priority,
                                           continue_job=continue_job)
        return Job.from_pb(self._call(self.stub.SubmitJob, req, repeatable=True))

    def with_scenario(self, job_id: str) -> tuple[Job, dict]:
        """The job, and its scenario as a dict in case-file form (one call)."""
        j = self._call(self.stub.GetJob,
                       service_pb2.GetJobRequest(job_id=job_id, with_scenario=True), True)
        return Job.from_pb(j), json_format.MessageToDict(j.scenario,
                                                         preserving_proto_field_name=True)

    def scenario(self, job_id: str) -> dict:
        """The scenario a job runs, as a dict in case-file form (scenario.save
        writes it as a case file)."""
        return self.with_scenario(job_id)[1]

    def run_on(self, job_id: str, duration: float | None = None, request_id: str | None = None,
               labels: dict[str, str] | None = None, priority: int = 0) -> Job:
        """Continues a finished job without its case file, as a new job: a
        CANCELLED job, or one a stop limit ended (JobSummary.stopped), to its
        own duration (or `duration`), any finished job to a longer `duration`
        (s). The scenario is the job's, from the server, without the stop
        limits of a job they stopped (so that it runs on), and so are the
        labels, with `labels` added over them; see submit(continue_job=...)."""
        job, sc = self.with_scenario(job_id)
        if job.summary.stopped:
            drop_stop_limits(sc)
        if duration is not None:
            sc.setdefault("numerics", {})["duration"] = float(duration)
        return self.submit(sc, request_id=request_id, labels={**job.labels, **(labels or {})},
                           priority=priority, continue_job=job_id)

    def validate(self, scenario) -> Validation:
        """Dry run: the violations, or the particle count and estimates."""
        r = self._call(self.stub.ValidateScenario,
                       service_pb2.ValidateScenarioRequest(scenario=as_message(scenario)), True)
        return Validation(r.valid, [(v.field, v.description) for v in r.violations],
                          r.fluid_particles, r.estimated_steps, r.estimated_memory_bytes)

    def server_info(self, retry: bool = True) -> ServerInfo:
        """The server: build, executor, slots and cores, limits, queue, free
        space, whom it takes this client for. Servers before 2026-12-24
        (second session) raise ServerError (UNIMPLEMENTED)."""
        return ServerInfo.from_pb(self._call(self.stub.GetServerInfo,
                                             service_pb2.GetServerInfoRequest(), retry))

    def get(self, job_id: str, retry: bool = True) -> Job:
        """The job; retry=False: an error at once when the server is away
        (no reconnecting)."""
        return Job.from_pb(self._call(self.stub.GetJob, service_pb2.GetJobRequest(job_id=job_id),
                                      retry))

    def cancel(self, job_id: str) -> Job:
        return Job.from_pb(self._call(self.stub.CancelJob, service_pb2.CancelJobRequest(job_id=job_id)))

    def delete(self, job_id: str) -> None:
        """Removes a finished job and its results."""
        self._call(self.stub.DeleteJob, service_pb2.DeleteJobRequest(job_id=job_id))

    def list(self, state: str | None = None, label: str = "", retry: bool = True) -> list[Job]:
        """Your jobs in the order they were submitted (oldest first); state e.g.
        "RUNNING", label "key=value". retry=False: an error at once when the
        server is away."""
        code = service_pb2.JobState.Value(state) if state else 0
        jobs, token = [], ""
        while True:
            r = self._call(self.stub.ListJobs, service_pb2.ListJobsRequest(
                page_token=token, state=code, label=label), retry)
            jobs.extend(Job.from_pb(j) for j in r.jobs)
            token = r.next_page_token
            if not token:
                return jobs

    # Following a job.
    def watch(self, job_id: str, from_seq: int = 0, reconnect_for: float | None = None,
              on_reconnect: Callable[[str, float], None] | None = None) -> Iterator[Event]:
        """Every event from from_seq to the end of the job, each exactly once.
        When the connection drops (or the server restarts) it reconnects, with
        backoff (at most 5 s between tries), for up to `reconnect_for` seconds
        of the server being away (default: the client's, 300 s; FIRST_CONTACT,
        10 s, before the client has reached the server at all), and resumes
        after the last sequence number it yielded; `on_reconnect(why,
        seconds_away)` (default: the client's) is called before each try (the
        command line says so on stderr). Raises ServerUnavailable when the
        server stays away longer. (Before 2026-12-24: 8 tries, about 27 s,
        after which a sweep or safe-level search of hours stopped.)"""
        away = _Away(self, self.reconnect_for if reconnect_for is None else reconnect_for,
                     on_reconnect)
        nxt = from_seq
        while True:
            tried_at = time.monotonic()
            try:
                for ev in self.stub.WatchJob(service_pb2.WatchJobRequest(job_id=job_id, from_seq=nxt),
                                             metadata=self._md):
                    if ev.seq < nxt:
                        continue  # already yielded before a reconnect
                    nxt = ev.seq + 1
                    away.back()
                    yield Event.from_pb(ev)
                return
            except grpc.RpcError as e:
                # A stream open for a while before it broke (a quiet job,
                # queued or between progress reports): a new loss.
                away.retry(e, (grpc.StatusCode.UNAVAILABLE, grpc.StatusCode.CANCELLED,
                               grpc.StatusCode.UNKNOWN),
                           new_loss=time.monotonic() - tried_at > STREAM_LIVED)

    def wait(self, job_id: str, timeout: float | None = None,
             progress: Callable[[Progress], None] | None = None,
             on_reconnect: Callable[[str, float], None] | None = None) -> Job:
        """Follows the job to its end and returns it; `progress` is called
        with each progress event, `on_reconnect` as for watch(). Raises
        TimeoutError after `timeout` s."""
        start = time.monotonic()
        for ev in self.watch(job_id, on_reconnect=on_reconnect):
            if ev.progress and progress:
                progress(ev.progress)
            if timeout is not None and time.monotonic() - start > timeout:
                raise TimeoutError(f"job {job_id} still running after {timeout} s")
        return self.get(job_id)

    # Results.
    def events_so_far(self, job_id: str) -> Iterator[Event]:
        """The job's events up to now: those of a finished job, or a running
        one's recorded before the call (watch() would follow it to its end)."""
        last = self.get(job_id).last_seq
        for ev in self.watch(job_id):
            yield ev
            if ev.seq >= last:
                return

    def runup(self, job_id: str, follow: bool = True) -> RunupSeries:
        """The run-up time series of a job (from its probe samples): time (T,)
        and runup (T, banks), m above still water (-inf while a bank is dry).
        A running job is followed to its end, or with follow=False read as far
        as it has got."""
        return RunupSeries.from_events(self.watch(job_id) if follow else
                                       self.events_so_far(job_id))

    def bodies(self, job_id: str, follow: bool = True) -> BodySeries:
        """The rigid-body time series of a job (from its probe samples): time
        (T,) and bodies (T, bodies, 11), columns slidewave.types.BODY_COLUMNS;
        `follow` as for runup()."""
        return BodySeries.from_events(self.watch(job_id) if follow else
                                      self.events_so_far(job_id))

    def energy(self, job_id: str, follow: bool = True) -> EnergySeries:
        """The energy budget's time series of a job (from its probe samples):
        time (T,) and, by name ("kinetic_energy", "potential_energy",
        "internal_energy", "reset_energy", "wall_work", "removed_energy",
        "removed_potential_energy"), arrays (T, materials) in J/m; `follow` as
        for runup()."""
        return EnergySeries.from_events(self.watch(job_id) if follow else
                                        self.events_so_far(job_id))

    def snapshot_count(self, job_id: str) -> int:
        """How many snapshots a job has: a finished job's all, a running one's
        written so far (GetSnapshot serves those)."""
        job = self.get(job_id)
        return job.summary.snapshots if job.done else snapshots_in(self.events_so_far(job_id))

    def snapshot(self, job_id: str, index: int = -1, fields: list[str] | None = None) -> dict:
        """One snapshot as numpy arrays by field (position and velocity (N, 2),
        the rest (N,)), plus "time" and "index"."""
        req = service_pb2.GetSnapshotRequest(job_id=job_id, index=index, fields=fields or [])
        parts: dict[str, list] = {}
        comps: dict[str, int] = {}
        out: dict = {}
        try:
            for ch in self.stub.GetSnapshot(req, metadata=self._md):
                parts.setdefault(ch.field, []).append(np.array(ch.values))
                comps[ch.field] = ch.components or 1
                out["time"], out["index"], out["count"] = ch.time, ch.index, ch.count
        except grpc.RpcError as e:
            raise from_rpc(e) from None
        for name, chunks in parts.items():
            a = np.concatenate(chunks) if chunks else np.zeros(0)
            if comps[name] > 1:
                a = a.reshape(-1, comps[name])
            if name in ("material", "kind", "id"):
                a = a.astype(np.int64)
            out[name] = a
        return out

    def download(self, job_id: str, path: str | Path, xdmf: bool = True) -> Path:
        """The job's HDF5 result, checked against the server's SHA-256; the
        file is written to a temporary name and renamed when it checks out
        (nothing is left behind when it does not). A directory as `path` gets
        JOB_ID.h5 in it; missing parent directories are made. With `xdmf`
        (the default) the XDMF file through which ParaView reads its
        snapshots is written beside it (results.write_xdmf: FILE.xdmf, as
        slidewave-run writes it; before 2026-12-23, third session, a download
        came without it and ParaView could not open it). Returns the HDF5
        file's path."""
        path = Path(path)
        if path.is_dir():
            path = path / f"{job_id}.h5"
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".part")
        try:
            with open(tmp, "wb") as f:
                sha, ours = self._download_into(job_id, f)
                f.flush()
                os.fsync(f.fileno())  # on the disk before it takes the file's name
            if sha and ours != sha:
                raise ChecksumMismatch("DATA_LOSS", f"{path}: SHA-256 {ours} != server's {sha}")
            tmp.replace(path)
            if xdmf:
                from slidewave.results import write_xdmf  # h5py only where it is needed

                write_xdmf(path)
        except grpc.RpcError as e:
            tmp.unlink(missing_ok=True)
            raise from_rpc(e) from None
        except BaseException:  # a full disk, a rename refused, Ctrl-C: no .part is left
            tmp.unlink(missing_ok=True)
            raise
        return path

    def _download_into(self, job_id: str, f) -> tuple[str, str]:
        """Writes the result's bytes to `f`; returns the server's SHA-256 and
        that of the bytes written. A stream that breaks off (the server
        restarting, the network) is resumed from the bytes already written
        (DownloadResult's offset) within the client's reconnect window, from
        the start if the file's size changed meanwhile."""
        have, total, sha = 0, None, ""
        h = hashlib.sha256()
        away, restarts = _Away(self, self.reconnect_for), 0
        while True:
            try:
                for chunk in self.stub.DownloadResult(
                        service_pb2.DownloadResultRequest(job_id=job_id, offset=have),
                        metadata=self._md):
                    if total is None:
                        total = chunk.total_size
                    elif chunk.total_size != total or chunk.offset != have:
                        raise _Restart()  # another file than the one begun: start again
                    f.write(chunk.data)
                    h.update(chunk.data)
                    have += len(chunk.data)
                    sha = chunk.sha256 or sha
                    away.back()
                return sha, h.hexdigest()
            except _Restart:
                restarts += 1
                if restarts > 3:
                    raise ChecksumMismatch("DATA_LOSS", f"job {job_id}'s result changed size "
                                           "three times while it was downloaded") from None
                f.seek(0)
                f.truncate()
                h = hashlib.sha256()
                have, total = 0, None
            except grpc.RpcError as e:
                if not self._reached:
                    raise from_rpc(e) from None
                away.retry(e)


def job_json(job: Job) -> str:
    return json.dumps(job.to_dict(), indent=2)


__all__ = ["Client", "TERMINAL", "state_name", "load_scenario", "job_json", "SNAPSHOT_FIELDS",
           "json_format"]
