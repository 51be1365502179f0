# Minimal Debian systems for scripts/build-module-debian13 and scripts/test-portable (sourced, not run).
# Each is made by `debootstrap --variant=minbase` from Debian's archive plus the packages asked for
# (--no-install-recommends), and kept in $FACESYNTH_CHROOT_DIR under a key of its suite and package list:
# a second run with the same list reuses it and downloads nothing; another list makes it anew. Downloaded
# .debs are kept per suite, so making one anew downloads only what is new. Commands run in a mount
# namespace of their own, so no mount outlives them. Needs root, debootstrap and unshare.
chroot_root=${FACESYNTH_CHROOT_DIR:-/var/cache/facesynth/chroots}
debian_mirror=${FACESYNTH_DEBIAN_MIRROR:-http://deb.debian.org/debian}

# in_chroot DIR COMMAND: runs the bash command line COMMAND inside DIR with /proc, /sys, /dev, /dev/pts, a
# fresh /dev/shm and /tmp, and a clean environment. CHROOT_BINDS="HOST:INSIDE[:ro] ..." binds more folders.
in_chroot() {
  local dir=$1 command=$2
  unshare --mount --fork bash -euc '
    dir=$1 command=$2
    mount -t proc proc "$dir/proc"
    [ -e "$dir/etc/mtab" ] || ln -s /proc/self/mounts "$dir/etc/mtab"  # as a booted Debian has it
    mount --rbind /sys "$dir/sys"
    mount --bind /dev "$dir/dev"
    mount --bind /dev/pts "$dir/dev/pts"
    mount -t tmpfs -o mode=1777 shm "$dir/dev/shm"
    mount -t tmpfs -o mode=1777 tmp "$dir/tmp"
    for bind in ${CHROOT_BINDS:-}; do
      IFS=: read -r host inside mode <<<"$bind"
      mkdir -p "$dir$inside"
      mount --bind "$host" "$dir$inside"
      [ "$mode" != ro ] || mount -o remount,bind,ro "$dir$inside"
    done
    exec chroot "$dir" /usr/bin/env -i HOME=/root LANG=C.UTF-8 TERM=dumb DEBIAN_FRONTEND=noninteractive \
      PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin /bin/bash -euc "$command"
  ' in_chroot "$dir" "$command"
}

# make_chroot NAME SUITE PACKAGE...: prints the folder of a minimal SUITE system with PACKAGE... installed.
make_chroot() {
  local name=$1 suite=$2
  shift 2
  local dir=$chroot_root/$name key="$suite: $*" debs=$chroot_root/debs-$suite
  if [ -f "$dir/.facesynth-chroot" ] && [ "$(cat "$dir/.facesynth-chroot")" = "$key" ]; then
    echo "$dir"
    return 0
  fi
  rm -rf "$dir" "$dir.partial"
  mkdir -p "$debs/partial"
  echo "chroot: making $name ($suite, with $*) in $dir" >&2
  if ! debootstrap --variant=minbase --cache-dir="$debs" "$suite" "$dir.partial" "$debian_mirror" \
      >"$chroot_root/$name.log" 2>&1; then
    tail -n 20 "$chroot_root/$name.log" >&2
    echo "chroot: debootstrap $suite failed (log: $chroot_root/$name.log)" >&2
    return 1
  fi
  [ ! -f /etc/resolv.conf ] || cp -L /etc/resolv.conf "$dir.partial/etc/resolv.conf"
  CHROOT_BINDS="$debs:/var/cache/apt/archives" in_chroot "$dir.partial" \
    "apt-get update -qq && apt-get install -y -qq --no-install-recommends $* >/dev/null" >&2 || {
    echo "chroot: installing $* in $name failed" >&2
    return 1
  }
  echo "$key" >"$dir.partial/.facesynth-chroot"
  mv "$dir.partial" "$dir"
  echo "$dir"
}
