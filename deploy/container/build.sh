#!/usr/bin/env bash
# Builds the scentswarm image of deploy/container/Dockerfile from the release
# binaries `cargo build --release` made, stripped of debug info, and prints its
# size.
#
#   deploy/container/build.sh [--base IMAGE] [--tag TAG] [--target DIR]
#
# --base   the image to build on (default debian:bookworm-slim; on a machine
#          that can pull nothing, make one with make-base.sh)
# --tag    the image's name (default scentswarm:latest)
# --target the directory of the binaries (default target/release)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
base=debian:bookworm-slim tag=scentswarm:latest target=$here/../../target/release
while (($#)); do
  case $1 in
    --base) base=${2:?--base needs an image}; shift 2 ;;
    --tag) tag=${2:?--tag needs a name}; shift 2 ;;
    --target) target=${2:?--target needs a directory}; shift 2 ;;
    *) echo "build.sh: unknown argument '$1' (see the header of $0)" >&2; exit 2 ;;
  esac
done
command -v docker >/dev/null || { echo "build.sh: docker is not installed" >&2; exit 1; }
ctx=$(mktemp -d)
trap 'rm -rf "$ctx"' EXIT
mkdir "$ctx/bin"
for b in scentswarm world agent; do
  [ -x "$target/$b" ] || { echo "build.sh: $target/$b is missing (cargo build --release first)" >&2; exit 1; }
  strip --strip-debug -o "$ctx/bin/$b" "$target/$b"
done
cp "$here/Dockerfile" "$ctx/Dockerfile"
docker build -q --build-arg "BASE=$base" -t "$tag" "$ctx" >/dev/null
bytes=$(docker image inspect -f '{{.Size}}' "$tag")
echo "$tag: $(awk -v b="$bytes" 'BEGIN { printf "%.1f MB", b / 1e6 }') (binaries $(du -ch "$ctx"/bin/* | tail -1 | cut -f1) stripped of debug info, on $base)"
