# parallax in a container: the image the Kubernetes example of docs/sharding.md runs.
#
# Build from the repository root (the build context must be the checkout):
#   docker build -f docs/container/Dockerfile -t parallax:0.1.0 .
# The steps are the README's: `cargo build --release` (with the lock file), and at run time
# `apt-get install -y mesa-vulkan-drivers libvulkan1 fonts-dejavu-core` (Mesa's software Vulkan
# driver lavapipe, and the font of the training plots). Keep the two in step.

# Build stage: the workspace's toolchain (rust-version 1.95) on Debian bookworm.
FROM rust:1.95-slim-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release --locked --bin parallax

# Run stage: Debian bookworm with Mesa's software Vulkan driver; no GPU needed.
FROM debian:bookworm-slim
RUN apt-get update \
    && DEBIAN_FRONTEND=noninteractive apt-get install -y \
        mesa-vulkan-drivers libvulkan1 fonts-dejavu-core \
    && rm -rf /var/lib/apt/lists/*
COPY --from=build /src/target/release/parallax /usr/local/bin/parallax
# The repository's scene files, so a job can name them by the same relative paths as on a
# checkout (`parallax generate scenes/scenes/thesis-rooms.json ...`).
COPY --from=build /src/scenes/scenes /opt/parallax/scenes/scenes
COPY --from=build /src/scenes/examples /opt/parallax/scenes/examples
WORKDIR /opt/parallax
# Silences Mesa's device-select layer warning (as in the README and docs/ci.md).
ENV NODEVICE_SELECT=1
# Datasets go to a mounted volume (the Kubernetes example mounts its claim here).
VOLUME /data
CMD ["parallax", "--help"]
