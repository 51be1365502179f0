# Minimal Debian systems for scripts/build-modules-debian11, build-test-python-debian11 and test-portable (sourced, not run).
# Each is made by `debootstrap --variant=minbase` from Debian's archive plus the packages asked for
# (--no-install-recommends), and kept in $FACESYNTH_CHROOT_DIR under a key of its suite and package list:
# a second run with the same list reuses it and downloads nothing; another list makes it anew. Downloaded
# .debs are kept per suite, so making one anew downloads only what is new. Commands run in a mount
# namespace of their own, so no mount outlives them. Needs root, debootstrap and unshare.
chroot_root=${FACESYNTH_CHROOT_DIR:-/var/cache/facesynth/chroots}
# The archive: debootstrap's own default unless FACESYNTH_DEBIAN_MIRROR names one; other releases' packages
# (foreign_apt) from the Debian archive the host's apt already uses.
debian_mirror=${FACESYNTH_DEBIAN_MIRROR:-}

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
  if ! debootstrap --variant=minbase --cache-dir="$debs" "$suite" "$dir.partial" ${debian_mirror:+"$debian_mirror"} \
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

# debian11_build_system: prints the folder of the Debian 11 system the zip's native parts are built in
# (scripts/build-modules-debian11) and the test Python with them (scripts/build-test-python-debian11).
# OpenCV's core and imgproc alone: libopencv-dev would pull every OpenCV module with VTK, GDAL and Qt. The
# codec libraries are libtiff's (it is built against them there).
debian11_build_system() {
  make_chroot debian11-build bullseye g++ cmake make pkg-config patchelf python3 ccache libopencv-core-dev \
    libopencv-imgproc-dev libblas-dev liblapack-dev libfftw3-dev nlohmann-json3-dev zlib1g-dev libpng-dev \
    libjpeg-dev libopenexr-dev libavformat-dev libavcodec-dev libswscale-dev libavutil-dev libzstd-dev \
    liblzma-dev libwebp-dev libjbig-dev libdeflate-dev
}

# Another Debian release's packages, fetched without touching the host's apt: an apt of its own per suite
# (its lists in $chroot_root/apt-SUITE, updated at most once a day), verified by the host's keyring as the
# host's own downloads are.
foreign_apt() {
  local suite=$1
  shift
  local dir=$chroot_root/apt-$suite
  local mirror=${debian_mirror:-$(apt-get indextargets --format '$(REPO_URI)' 2>/dev/null | grep -m 1 '/debian/$')}
  [ -n "$mirror" ] || { echo "chroot: no Debian archive in the host's apt sources; set FACESYNTH_DEBIAN_MIRROR" >&2; return 1; }
  mkdir -p "$dir/lists/partial" "$dir/cache/archives/partial"
  printf 'deb %s %s main\ndeb-src %s %s main\n' "$mirror" "$suite" "$mirror" "$suite" >"$dir/sources.list"
  local options=(-o "Dir::Etc::SourceList=$dir/sources.list" -o Dir::Etc::SourceParts=/dev/null
                 -o "Dir::State::Lists=$dir/lists" -o "Dir::Cache=$dir/cache" -o Dir::State::status=/dev/null
                 -o APT::Sandbox::User=root)
  if [ -z "$(find "$dir/lists" -maxdepth 1 -name '*Packages*' -mtime -1 2>/dev/null | head -n 1)" ]; then
    apt-get "${options[@]}" update -qq >&2
  fi
  apt-get "${options[@]}" "$@"
}

# debs_of SUITE DIR PACKAGE...: the newest .deb of each PACKAGE in Debian SUITE, downloaded into DIR (kept).
debs_of() {
  local suite=$1 dir=$2
  shift 2
  mkdir -p "$dir"
  (cd "$dir" && foreign_apt "$suite" download -qq "$@" >/dev/null)
}

# source_of SUITE DIR PACKAGE [SKIP]: PACKAGE's source in Debian SUITE unpacked into DIR/PACKAGE with
# Debian's patches applied (its debian/ folder beside, for the copyright), the files whose names match the
# regular expression SKIP not downloaded (dlib's 200 MB of models). Each file's hash is checked by apt.
source_of() {
  local suite=$1 dir=$2 package=$3 skip=${4:-^$}
  local downloads=$dir/$package.downloads
  mkdir -p "$downloads"
  local uri name hash wanted=()
  while read -r uri name _ hash; do
    uri=${uri//\'/}
    [[ $name =~ $skip ]] && continue
    wanted+=("$name")
    [ -f "$downloads/$name" ] || /usr/lib/apt/apt-helper -o APT::Sandbox::User=root download-file "$uri" \
      "$downloads/$name" "$hash" >/dev/null
  done < <(foreign_apt "$suite" source --print-uris -qq "$package")
  [ ${#wanted[@]} -gt 0 ] || { echo "source_of: no source package $package in $suite" >&2; return 1; }
  for name in "$downloads"/*; do  # a version the archive has since replaced
    [[ " ${wanted[*]} " == *" $(basename "$name") "* ]] || rm -f "$name"
  done
  local stamp
  stamp=$(cd "$downloads" && ls)
  if [ -f "$dir/$package/.unpacked" ] && [ "$(cat "$dir/$package/.unpacked")" = "$stamp" ]; then return 0; fi
  rm -rf "$dir/$package"
  mkdir -p "$dir/$package"
  local orig
  orig=$(ls "$downloads"/*.orig.tar.* | grep -v -- '-[a-z-]*\.tar\.' | head -n 1)
  tar -xf "$orig" -C "$dir/$package" --strip-components=1
  tar -xf "$(ls "$downloads"/*.debian.tar.*)" -C "$dir/$package"
  if [ -f "$dir/$package/debian/patches/series" ]; then
    local patch file
    while read -r patch _; do
      file=$dir/$package/debian/patches/$patch
      if patch -d "$dir/$package" -p1 -s -f --dry-run <"$file" >/dev/null; then
        patch -d "$dir/$package" -p1 -s -f <"$file" >/dev/null
      elif grep '^+++ ' "$file" | sed 's|^+++ [^/]*/||; s|\s.*||' | while read -r target; do
             [ ! -e "$dir/$package/$target" ] && [ ! -e "$dir/$package/$(dirname "$target")" ] || exit 1
           done; then
        :  # every file it patches is in a part of the source not downloaded (opencv's contrib, say)
      else
        echo "source_of: Debian's $patch does not apply to $package" >&2
        return 1
      fi
    done < <(grep -v '^\s*\(#\|$\)' "$dir/$package/debian/patches/series")
  fi
  echo "$stamp" >"$dir/$package/.unpacked"
}
