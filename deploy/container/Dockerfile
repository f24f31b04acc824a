# One image with scentswarm's release binaries (scentswarm, world, agent),
# stripped of debug info: the world, each host and the view of
# deploy/compose.yaml run from it. Build it with deploy/container/build.sh,
# which stages what `cargo build --release` made into the build context's
# bin/ (strip --strip-debug) and passes the base:
#
#   deploy/container/build.sh                     # FROM debian:bookworm-slim
#   deploy/container/build.sh --base IMAGE        # any base with the binaries' glibc
#
# A machine that can pull no image makes its base from its own libraries:
# deploy/container/make-base.sh TAG (what CI does).
ARG BASE=debian:bookworm-slim
FROM ${BASE}
COPY bin/ /usr/local/bin/
ENV PATH=/usr/local/bin:/usr/bin:/bin
WORKDIR /runs
# No shell is needed: compose gives every command in exec form.
CMD ["/usr/local/bin/scentswarm", "--help"]
