# gustlimit: multi-stage build, small non-root runtime image.
#
# The base images are build arguments, so the same file builds from registry images or from
# local ones (scripts/container-smoke.sh builds both stages from a local debootstrap image).
ARG RUST_IMAGE=docker.io/library/rust:1.95-slim-bookworm
ARG RUNTIME_IMAGE=docker.io/library/debian:bookworm-slim

FROM ${RUST_IMAGE} AS build
# The official Rust image's locations; a local base image mounts a toolchain there.
ENV RUSTUP_HOME=/usr/local/rustup \
    CARGO_HOME=/usr/local/cargo \
    PATH=/usr/local/cargo/bin:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
WORKDIR /src
COPY Cargo.toml Cargo.lock rustfmt.toml ./
COPY src src
COPY config config
COPY benches benches
# The reproduction document compiles in the paper's figures from the tests' reference file.
COPY tests/data/xu_guo_2003_reference.json tests/data/xu_guo_2003_reference.json
# Stripped of its symbols (21.0 MB against 25.2 MB: code and the embedded Swagger UI are most
# of it); panics still name their place.
RUN CARGO_PROFILE_RELEASE_STRIP=symbols cargo build --release --locked --bin gustlimit \
    && cp target/release/gustlimit /gustlimit

FROM ${RUNTIME_IMAGE} AS runtime
COPY --from=build /gustlimit /usr/local/bin/gustlimit
COPY config/default.toml /etc/gustlimit/config.toml
# The fleet: mount a folder of vehicle class files over this one to add classes.
COPY config/vehicles /etc/gustlimit/vehicles
# The sites: mount a folder of site files over this one (a Kubernetes ConfigMap, deploy/).
COPY config/sites /etc/gustlimit/sites
# The system of record's SQLite file lives on a volume the service's user owns.
RUN mkdir -p /var/lib/gustlimit && chown 10001:10001 /var/lib/gustlimit
VOLUME ["/var/lib/gustlimit"]
# No shell tools needed at run time: the health check is the binary itself.
USER 10001:10001
EXPOSE 8080
ENV GUSTLIMIT_LOG__FORMAT=json \
    GUSTLIMIT_FLEET__DIR=/etc/gustlimit/vehicles \
    GUSTLIMIT_SITES__DIR=/etc/gustlimit/sites \
    GUSTLIMIT_STORE__PATH=/var/lib/gustlimit/gustlimit.sqlite3
HEALTHCHECK --interval=10s --timeout=3s --start-period=5s --retries=3 \
    CMD ["/usr/local/bin/gustlimit", "healthcheck", "--config", "/etc/gustlimit/config.toml"]
ENTRYPOINT ["/usr/local/bin/gustlimit"]
CMD ["serve", "--config", "/etc/gustlimit/config.toml"]
