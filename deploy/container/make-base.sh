#!/usr/bin/env bash
# Makes a base image for deploy/container/Dockerfile on a machine that can pull
# none: nothing but the C libraries the given binaries link to (as ldd lists
# them, from this machine), an empty /tmp, and the files glibc reads to
# resolve names; `docker import`ed as TAG.
#
#   deploy/container/make-base.sh TAG target/release/scentswarm target/release/world target/release/agent
set -euo pipefail
tag=${1:?usage: make-base.sh TAG BINARY...}
shift
(($#)) || { echo "make-base.sh: give the binaries whose libraries the base needs" >&2; exit 2; }
command -v docker >/dev/null || { echo "make-base.sh: docker is not installed" >&2; exit 1; }
root=$(mktemp -d)
trap 'rm -rf "$root"' EXIT
for b in "$@"; do
  [ -x "$b" ] || { echo "make-base.sh: $b is not an executable (cargo build --release first)" >&2; exit 1; }
  # "libX.so => /path (addr)" and the loader's "/lib64/ld-linux-x86-64.so.2 (addr)".
  ldd "$b" | awk '$2 == "=>" && $3 ~ /^\// { print $3 } $1 ~ /^\// { print $1 }'
done | sort -u | while read -r lib; do
  mkdir -p "$root$(dirname "$lib")"
  cp -L "$lib" "$root$lib"
done
mkdir -p "$root/tmp" "$root/etc" "$root/runs"
chmod 1777 "$root/tmp"
echo 'root:x:0:0:root:/:/nonexistent' >"$root/etc/passwd"
echo 'root:x:0:' >"$root/etc/group"
echo 'hosts: files dns' >"$root/etc/nsswitch.conf"
tar -C "$root" -c . | docker import - "$tag" >/dev/null
echo "$tag: $(du -sh "$root" | cut -f1) of libraries from this machine"
