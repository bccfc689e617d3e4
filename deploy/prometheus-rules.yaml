# Prometheus alerting rules for slidewave-server's metrics (--metrics, port 9464
# in the image; docs/service.md lists them). Load with `rule_files:` in
# prometheus.yml; the scrape job is assumed to be named "slidewave" (change
# `job="slidewave"` below if yours is not). tests/python/test_deploy.py checks
# that every metric named here is one a running server exports.
groups:
  - name: slidewave
    rules:
      - alert: SlidewaveDown
        expr: up{job="slidewave"} == 0
        for: 5m
        labels:
          severity: critical
        annotations:
          summary: "slidewave-server on {{ $labels.instance }} does not answer"
          description: >-
            No metrics for 5 minutes. Queued and running jobs are kept in the job
            store and go on when the server is back (running ones from their last
            checkpoint); clients following jobs give up after 5 minutes away.

      - alert: SlidewaveWaitingForRoom
        expr: slidewave_waiting_for_room == 1
        for: 5m
        labels:
          severity: critical
        annotations:
          summary: "slidewave on {{ $labels.instance }}: the data directory is full"
          description: >-
            A full disk stopped a job; queued jobs wait until the data directory's
            file system has the room it needs (`slidewave status JOB` says how
            much: Job.waiting). Free space there (or delete finished jobs with
            `slidewave delete`); the queue goes on by itself within 5 s.

      - alert: SlidewaveQueueNotMoving
        expr: >-
          slidewave_jobs{state="QUEUED"} > 0
          and on(instance, job) slidewave_jobs{state="RUNNING"} == 0
          unless on(instance, job) slidewave_waiting_for_room == 1
        for: 15m
        labels:
          severity: warning
        annotations:
          summary: "slidewave on {{ $labels.instance }}: jobs queued, none running"
          description: >-
            {{ $value }} jobs have been queued for 15 minutes with no job running
            and no full disk to explain it. See the server's log.

      - alert: SlidewaveSlurmJobsPending
        expr: slidewave_slurm_pending_jobs > 0
        for: 1h
        labels:
          severity: warning
        annotations:
          summary: "slidewave on {{ $labels.instance }}: batch jobs pending in Slurm for an hour"
          description: >-
            {{ $value }} running jobs (--executor slurm) have batch jobs that Slurm
            has not started for an hour. `slidewave list` stars them (RUNNING*) and
            says Slurm's reason under the table: a busy cluster (Resources,
            Priority) clears by itself; PartitionTimeLimit or BadConstraints do not
            (change --slurm-time or --slurm-cpus, or the partition).

      - alert: SlidewaveJobsFailing
        expr: delta(slidewave_jobs{state="FAILED"}[30m]) > 0
        labels:
          severity: warning
        annotations:
          summary: "slidewave on {{ $labels.instance }}: jobs failed in the last 30 min"
          description: >-
            `slidewave list --state FAILED` names them and `slidewave status JOB`
            gives each one's reason (an unstable run, a scenario the solver could
            not build, a batch job lost three times).
