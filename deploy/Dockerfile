# slidewave-server on Debian 12. Build from the repository root:
#   docker build -f deploy/Dockerfile -t slidewave .
FROM debian:12 AS build
RUN apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      build-essential cmake pkg-config git libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev \
      protobuf-compiler libeigen3-dev libhdf5-dev libsqlite3-dev libssl-dev prometheus-cpp-dev libgtest-dev \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /src
# .dockerignore keeps a local build/ out (its CMakeCache.txt names another path);
# .git comes in, and git above, so that the binaries record their commit.
COPY . .
RUN cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DSLIDEWAVE_BUILD_TESTS=OFF \
      -DSLIDEWAVE_BUILD_BENCH=OFF \
    && cmake --build build -j "$(nproc)" --target slidewave-server slidewave-run

FROM debian:12-slim
RUN apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      libgrpc++1.51 libprotobuf32 libhdf5-103-1 libsqlite3-0 libssl3 libgomp1 \
      libprometheus-cpp-core1.0 libprometheus-cpp-pull1.0 \
    && rm -rf /var/lib/apt/lists/* \
    && useradd --system --home /var/lib/slidewave slidewave \
    && mkdir -p /var/lib/slidewave && chown slidewave /var/lib/slidewave
COPY --from=build /src/build/server/slidewave-server /src/build/server/slidewave-run /usr/local/bin/
USER slidewave
VOLUME /var/lib/slidewave
EXPOSE 50051 9464
# Off loopback the server requires a tokens file (mount it at /etc/slidewave/tokens).
ENTRYPOINT ["slidewave-server", "--data", "/var/lib/slidewave"]
CMD ["--listen", "0.0.0.0:50051", "--tokens", "/etc/slidewave/tokens", "--metrics", "0.0.0.0:9464"]
