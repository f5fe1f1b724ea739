"""Commands run as on a machine without Python: every Python installation of this machine hidden
in a private mount namespace (tmpfs over its folders, /dev/null over its programs and libraries),
and Debian root file systems made by debootstrap, for the tests of self-contained FMUs."""
import glob
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOTFS_CACHE = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "ansftsmc-tests" / "rootfs"


def python_installations():
    """(folders, files) of every Python of this machine: interpreters, their libraries, pyenv."""
    folders = {Path(p) for p in (sys.base_prefix, sys.prefix, sys.exec_prefix)}
    pyenv = Path(os.environ.get("PYENV_ROOT", Path.home() / ".pyenv"))
    if pyenv.is_dir():
        folders.add(pyenv)
    for pattern in ("/usr/lib/python3*", "/usr/local/lib/python3*", "/usr/lib/x86_64-linux-gnu/python3*"):
        folders.update(Path(p) for p in glob.glob(pattern) if Path(p).is_dir())
    files = set()
    for pattern in ("/usr/bin/python*", "/usr/local/bin/python*", "/usr/lib/x86_64-linux-gnu/libpython*",
                    "/usr/local/lib/libpython*"):
        files.update(Path(os.path.realpath(p)) for p in glob.glob(pattern))
    folders = {f.resolve() for f in folders if f.exists()}
    outer = {f for f in folders if not any(o != f and o in f.parents for o in folders)}
    files = {f for f in files if f.is_file() and not any(o in f.parents for o in outer)}
    return sorted(outer), sorted(files)


def namespaces_available():
    """Why mount namespaces cannot hide Python here, or None."""
    if shutil.which("unshare") is None or os.geteuid() != 0:
        return "needs root and unshare (util-linux)"
    probe = subprocess.run(["unshare", "--mount", "--propagation", "private", "true"], capture_output=True)
    return None if probe.returncode == 0 else f"unshare --mount failed: {probe.stderr.decode().strip()}"


def without_python(command, keep=(), remove=()):
    """``command`` wrapped to run with every Python of this machine hidden (but the paths in ``keep``),
    and the entries ``remove`` (a symbolic link, say, which a bind mount would follow) gone from their
    folders (an overlay with a whiteout over each folder)."""
    folders, files = python_installations()
    keep = {Path(os.path.realpath(k)) for k in keep}
    lines = ["set -e"]
    for entry in map(Path, remove):
        lines += ['layer=$(mktemp -d)', 'mkdir "$layer/upper" "$layer/work"', f'mknod "$layer/upper/{entry.name}" c 0 0',
                  f"mount -t overlay overlay -o lowerdir='{entry.parent}',upperdir=\"$layer/upper\","
                  f"workdir=\"$layer/work\" '{entry.parent}'"]
    lines += [f"mount -t tmpfs none '{f}'" for f in folders if f not in keep]
    lines += [f"mount --bind /dev/null '{f}'" for f in files if f not in keep]
    lines.append('exec "$@"')
    return ["unshare", "--mount", "--propagation", "private", "sh", "-c", "\n".join(lines), "sh", *map(str, command)]


def debian_rootfs(suite, include=()):
    """A minimal Debian ``suite`` root file system (debootstrap, minbase, with the packages
    ``include``), made once and kept in the user's cache: its path."""
    name = suite + "".join(f"+{package}" for package in sorted(include))
    target = ROOTFS_CACHE / name
    if (target / ".complete").is_file():
        return target
    if shutil.which("debootstrap") is None:
        raise RuntimeError("debootstrap (Debian package) is needed for the tests on another distribution")
    if target.exists():
        shutil.rmtree(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    command = ["debootstrap", "--variant=minbase", *([f"--include={','.join(include)}"] if include else []),
               suite, str(target)]
    done = subprocess.run(command, capture_output=True, text=True, timeout=900)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed:\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}")
    (target / ".complete").write_text(" ".join(command) + "\n")
    return target
