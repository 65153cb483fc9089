# crirl server image. Both stages install through deploy/install-deps.sh,
# the same script CI (.ci/run -> deploy/test.sh) runs, so every install step
# here is tested: the build stage with the toolchain, the runtime stage with
# `--runtime` (only the shared libraries the binaries load).
FROM debian:12 AS build
WORKDIR /src
COPY deploy/install-deps.sh deploy/install-deps.sh
RUN bash deploy/install-deps.sh
COPY . .
RUN cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DCRIRL_BUILD_TESTS=OFF \
      -DCRIRL_BUILD_BENCHMARKS=OFF \
 && cmake --build build --target crirl crirl-eval crirl_server

FROM debian:12 AS runtime
COPY deploy/install-deps.sh /tmp/install-deps.sh
RUN bash /tmp/install-deps.sh --runtime && rm /tmp/install-deps.sh && rm -rf /var/lib/apt/lists/*
COPY --from=build /src/build/server/crirl_server /usr/local/bin/crirl_server
COPY --from=build /src/build/client/crirl /usr/local/bin/crirl
COPY --from=build /src/build/client/crirl-eval /usr/local/bin/crirl-eval
RUN useradd --system --home /var/lib/crirl crirl && mkdir -p /var/lib/crirl \
 && chown crirl /var/lib/crirl
USER crirl
VOLUME /var/lib/crirl
# 50051 gRPC, 9464 Prometheus metrics (when --metrics-listen is given). The
# metrics endpoint binds loopback by default: to scrape from outside the
# container, pass --metrics-listen=0.0.0.0:9464 with --metrics-token-file.
EXPOSE 50051 9464
ENTRYPOINT ["/usr/local/bin/crirl_server"]
# The embedded SQLite store by default; replicas pass --store=postgresql://...
CMD ["--listen=0.0.0.0:50051", "--store=/var/lib/crirl/crirl.db", "--workers=2", \
     "--metrics-listen=127.0.0.1:9464"]
