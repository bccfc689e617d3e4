# docker compose -f deploy/compose.yaml up
services:
  slidewave:
    build:
      context: ..
      dockerfile: deploy/Dockerfile
    ports:
      - "127.0.0.1:50051:50051"
    volumes:
      - slidewave-data:/var/lib/slidewave
      - ./tokens:/etc/slidewave/tokens:ro
    # A CPU quota does not change the cores the server sees: keep OMP_NUM_THREADS, the
    # limit its jobs' threads take (docs/service.md), equal to it.
    cpus: 2
    environment:
      OMP_NUM_THREADS: "2"
    stop_signal: SIGTERM
    stop_grace_period: 60s  # running jobs checkpoint and are re-queued
volumes:
  slidewave-data:
