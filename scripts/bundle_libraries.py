"""Makes the native module carry the shared libraries it needs, as auditwheel's repair step does for a
manylinux wheel: every library the module reaches, except the ones every Linux system with Blender has,
is copied beside it under a name of its own (its content's hash in it, so no other copy of the same
library in Blender's process is taken for it), its DT_NEEDED entries renamed to match and its RPATH set
to $ORIGIN.

What stays the system's (and is not descended into): glibc (the floor is the build system's: 2.31 for the zip,
built on Debian 11 by scripts/build-modules-debian11), libstdc++ and libgcc_s, and the OpenGL/X11 libraries that Blender itself links (a second copy
of the GL dispatch library in one process breaks its OpenGL); these are auditwheel's manylinux whitelist.

Each bundled library's Debian copyright file goes beside it (libs/<tag>/copyright/PACKAGE): some are under
the GPL (FFTW, JBIG-KIT), which then covers the zip as a whole, as it covers Blender.

The video decoder plugins (libfacesynth_video_avformat<MAJOR>.so, one per FFmpeg release, which the module
finds in its RUNPATH) go into libs/<tag>/ as they are: FFmpeg's libraries, which they link, are left to the
system, because Blender on Debian links the same ones and they reach 165 MB with their codecs. Where none of
those releases is installed the module decodes through the ffmpeg program instead (video_reader.h).

Usage: bundle_libraries.py MODULE.so OUT_DIR [--plugin PLUGIN.so]...
  -> OUT_DIR/MODULE.so and OUT_DIR/libs/<python tag>/*.so* (the python tag, cp311 or cp313, from the
  module's file name). Prints what it bundled. Needs patchelf and dpkg.
"""
import hashlib
import pathlib
import re
import shutil
import subprocess
import sys

SYSTEM = re.compile(r"""^(
    ld-linux.*|linux-vdso\.so\..*|
    lib(c|m|dl|rt|pthread|util|resolv|nsl|anl|crypt|mvec)\.so\..*|
    libstdc\+\+\.so\..*|libgcc_s\.so\..*|
    lib(GL|GLX|GLdispatch|OpenGL|EGL|X11|Xext|Xrender|ICE|SM|xcb)\.so\..*|
    lib(glib|gobject|gthread)-2\.0\.so\..*
)$""", re.VERBOSE)


FFMPEG = re.compile(r"^lib(avformat|avcodec|avutil|swscale|swresample)\.so\..*$")


def run(*command):
    return subprocess.run(command, check=True, capture_output=True, text=True).stdout


def needed(path):
    return run("patchelf", "--print-needed", str(path)).split()


def resolved(path):
    """Every library `path` reaches, as the dynamic loader finds them here: {soname: file}."""
    found = {}
    for line in run("ldd", str(path)).splitlines():
        match = re.match(r"\s*(\S+) => (/\S+)", line)
        if match:
            found[match.group(1)] = pathlib.Path(match.group(2)).resolve()
        elif "not found" in line:
            raise SystemExit(f"bundle_libraries: {path} needs {line.split()[0]}, which is not installed here")
    return found


def bundled_name(soname, file):
    """libfoo.so.1 -> libfoo-<8 hex of its content's SHA-256>.so.1"""
    digest = hashlib.sha256(file.read_bytes()).hexdigest()[:8]
    stem, _, version = soname.partition(".so")
    return f"{stem}-{digest}.so{version}"


def debian_package(file):
    """The Debian package that installed `file` (dpkg knows it by the path it unpacked, maybe via /lib)."""
    for path in (file, pathlib.Path("/usr/lib") / file.relative_to("/lib") if file.is_relative_to("/lib") else None,
                 pathlib.Path("/lib") / file.relative_to("/usr/lib") if file.is_relative_to("/usr/lib") else None):
        if path is None:
            continue
        found = subprocess.run(["dpkg", "-S", str(path)], capture_output=True, text=True)
        if found.returncode == 0:
            return found.stdout.split(":")[0].strip()
    raise SystemExit(f"bundle_libraries: no Debian package owns {file}, so its licence is unknown")


def add_plugin(plugin, libs):
    """Copies the decoder plugin into libs/, refusing it if it needs more than FFmpeg and the base system, or
    another libavformat than the one it is named for."""
    major = re.search(r"avformat(\d+)\.so$", plugin.name)
    linked = [soname for soname in needed(plugin) if soname.startswith("libavformat.so.")]
    if not major or linked != [f"libavformat.so.{major.group(1)}"]:
        raise SystemExit(f"bundle_libraries: {plugin.name} links {', '.join(linked) or 'no libavformat'}, not the "
                         "libavformat its name says")
    for soname in needed(plugin):
        if not (SYSTEM.match(soname) or FFMPEG.match(soname)):
            raise SystemExit(f"bundle_libraries: {plugin.name} needs {soname}, which is neither FFmpeg's nor the base "
                             "system's")
    copy = libs / plugin.name
    shutil.copy2(plugin, copy)
    copy.chmod(0o755)
    run("patchelf", "--remove-rpath", str(copy))
    print(f"{plugin.name} -> {libs.name}/{plugin.name} (FFmpeg's libraries from the system)")


def main(module, out, plugins=()):
    module, out = pathlib.Path(module), pathlib.Path(out)
    tag = re.search(r"cpython-(\d)(\d+)", module.name)
    if not tag:
        raise SystemExit(f"bundle_libraries: {module.name} is not named like a CPython extension module")
    libs = out / "libs" / f"cp{tag.group(1)}{tag.group(2)}"
    shutil.rmtree(libs, ignore_errors=True)
    libs.mkdir(parents=True)
    files = resolved(module)

    # The closure, not descending into system libraries.
    names, pending = {}, [module]
    while pending:
        for soname in needed(pending.pop()):
            if SYSTEM.match(soname) or soname in names:
                continue
            if soname not in files:
                raise SystemExit(f"bundle_libraries: ldd did not resolve {soname}")
            names[soname] = bundled_name(soname, files[soname])
            pending.append(files[soname])

    licences = libs / "copyright"
    licences.mkdir()
    for soname in names:
        package = debian_package(files[soname])
        shutil.copy2(pathlib.Path("/usr/share/doc") / package / "copyright", licences / package)

    copies = [out / module.name]
    shutil.copy2(module, copies[0])
    for soname, name in sorted(names.items()):
        shutil.copy2(files[soname], libs / name)
        (libs / name).chmod(0o755)
        run("patchelf", "--set-soname", name, str(libs / name))
        copies.append(libs / name)
    for copy in copies:
        renames = [argument for soname in needed(copy) if soname in names
                   for argument in ("--replace-needed", soname, names[soname])]
        if renames:
            run("patchelf", *renames, str(copy))
        origin = "$ORIGIN" if copy.parent == libs else f"$ORIGIN/{libs.relative_to(out)}"
        run("patchelf", "--remove-rpath", str(copy))
        run("patchelf", "--set-rpath", origin, str(copy))
    for soname, name in sorted(names.items()):
        print(f"{soname} ({files[soname]}) -> {libs.relative_to(out)}/{name}")
    for plugin in plugins:
        add_plugin(pathlib.Path(plugin), libs)


if __name__ == "__main__":
    arguments, plugins = sys.argv[1:3], sys.argv[3:]
    if len(arguments) != 2 or len(plugins) % 2 or any(flag != "--plugin" for flag in plugins[::2]):
        raise SystemExit(__doc__)
    main(*arguments, plugins=plugins[1::2])
