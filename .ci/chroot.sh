#!/usr/bin/env bash
# Build (once, then cache) a chroot of the *other* Debian release and run a command in it
# with this repository bind-mounted at the same path inside it (so that checkouts in
# different folders never share, or pull away, each other's mount).
#
#   bash .ci/chroot.sh setup          # create or refresh the cached chroot
#   bash .ci/chroot.sh run CMD...     # run CMD inside it, in this checkout's folder
#   bash .ci/chroot.sh umount         # release its mounts
#
# The mirror is read from this machine's own apt sources; no host is written here.
set -euo pipefail

here=$(cd "$(dirname "$0")/.." && pwd)
native=$(. /etc/os-release && echo "$VERSION_CODENAME")
case "$native" in
  bookworm) other=trixie ;;
  trixie) other=bookworm ;;
  *) echo "chroot.sh: unsupported native release '$native'" >&2; exit 2 ;;
esac
cache=${DOLFINX_CELL_CHROOT_CACHE:-/var/cache/dolfinx_cell}
root="$cache/chroot-$other"
pkgs="python3-dolfinx python3-gmsh python3-pytest python3-pytest-xdist python3-matplotlib python3-scipy python3-venv python3-pip python3-setuptools python3-wheel python3-h5py make openssh-client"

mirror() {
  # First 'debian' archive URI in the machine's apt sources (deb822 or one-line form).
  local m
  m=$(grep -h -E '^\s*URIs:' /etc/apt/sources.list.d/*.sources 2>/dev/null \
        | awk '{print $2}' | grep -E '/debian/?$' | head -n1 || true)
  if [ -z "$m" ]; then
    m=$(grep -h -E '^\s*deb\s' /etc/apt/sources.list /etc/apt/sources.list.d/*.list 2>/dev/null \
          | awk '{for(i=2;i<=NF;i++) if ($i ~ /^[a-z]+:\/\//) {print $i; exit}}' \
          | grep -E '/debian/?$' | head -n1 || true)
  fi
  [ -n "$m" ] || { echo "chroot.sh: no Debian mirror found in apt sources" >&2; exit 2; }
  echo "${m%/}"
}

retry() {
  local n=0
  until "$@"; do
    n=$((n + 1)); [ "$n" -ge 3 ] && return 1
    echo "chroot.sh: '$*' failed, retry $n in 10 s" >&2; sleep 10
  done
}

mounts() {
  mountpoint -q "$root/proc" || mount -t proc proc "$root/proc"
  mountpoint -q "$root/dev" || { mount --rbind /dev "$root/dev"; mount --make-rslave "$root/dev"; }
  mountpoint -q "$root/sys" || { mount --rbind /sys "$root/sys"; mount --make-rslave "$root/sys"; }
  mkdir -p "$root/dev/shm"; mountpoint -q "$root/dev/shm" || mount -t tmpfs shm "$root/dev/shm"
  # this checkout, at its own path; a mount left by an earlier checkout that was removed
  # and cloned again at the same path shows another inode and is replaced
  mkdir -p "$root$here"
  if mountpoint -q "$root$here" && [ "$(stat -c %d:%i "$root$here")" != "$(stat -c %d:%i "$here")" ]; then
    umount -l "$root$here"
  fi
  mountpoint -q "$root$here" || mount --bind "$here" "$root$here"
}

umounts() {
  for p in "${here#/}" dev/shm dev sys proc; do
    mountpoint -q "$root/$p" && umount -l "$root/$p" || true
  done
}

setup() {
  command -v debootstrap >/dev/null || { apt-get update -q; DEBIAN_FRONTEND=noninteractive apt-get install -y -q debootstrap; }
  local m; m=$(mirror)
  if [ ! -f "$root/.complete" ]; then
    rm -rf "$root"; mkdir -p "$cache"
    echo "chroot.sh: debootstrap $other into $root"
    retry debootstrap --variant=minbase "$other" "$root" "$m"
    echo "deb $m $other main" > "$root/etc/apt/sources.list"
    touch "$root/.complete"
  fi
  if [ ! -f "$root/.pkgs" ] || [ "$(cat "$root/.pkgs")" != "$pkgs" ]; then
    cp /etc/resolv.conf "$root/etc/resolv.conf" 2>/dev/null || true
    mounts
    retry chroot "$root" apt-get update -q
    retry chroot "$root" env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends $pkgs
    echo "$pkgs" > "$root/.pkgs"
  fi
}

case "${1:-}" in
  setup) setup ;;
  run)
    shift
    mkdir -p "$cache"; exec 9>"$cache/.lock-$other"; flock 9; setup; mounts; flock -u 9
    chroot "$root" /usr/bin/env -i PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
      HOME=/root LANG=C.UTF-8 CI="${CI:-}" OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 \
      OMPI_MCA_btl='^tcp' OMPI_MCA_btl_vader_single_copy_mechanism=none OMPI_MCA_rmaps_base_oversubscribe=1 OMPI_MCA_mpi_yield_when_idle=1 \
      bash -c 'cd "$0" && "$@"' "$here" "$@"
    ;;
  umount) umounts ;;
  *) echo "usage: chroot.sh setup | run CMD... | umount" >&2; exit 2 ;;
esac
