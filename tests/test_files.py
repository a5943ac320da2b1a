"""Outputs that are not plain files (files.py): symbolic links are followed, character
devices written in place, FIFOs, sockets, block devices and folders refused (status 2),
failed writes (ENOSPC, EFBIG, EIO, permissions) status 1 with nothing half-written; through
write_paths / write_files and through gen-rp --out, gen-rp simulate --csv, gen-rp compare --out.
"""
import errno
import os
import resource
import shutil
import signal
import socket
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import one_line, run_cli
from gen_rp import files
from gen_rp.files import FileError, check_output, write_files, write_paths

# gen-rp simulate still stages through its own writer (simulate.py, helper "sim"); these
# cases pass once it writes through files.write_paths and checks with files.check_output.


def kinds(root: Path) -> dict:
    """name -> (file type, link text or bytes of a regular file); never opens a FIFO."""
    out = {}
    for p in sorted(root.rglob("*")):
        st = os.lstat(p)
        kind = stat.S_IFMT(st.st_mode)
        body = os.readlink(p) if stat.S_ISLNK(st.st_mode) else p.read_bytes() if stat.S_ISREG(st.st_mode) else None
        out[str(p.relative_to(root))] = (kind, body, st.st_mtime_ns if stat.S_ISREG(st.st_mode) else None)
    return out


@pytest.fixture
def alarm():
    """A refused FIFO must not block: fail the test after 20 s instead of hanging."""
    def ring(*_):
        raise TimeoutError("blocked on an output")
    old = signal.signal(signal.SIGALRM, ring)
    signal.alarm(20)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


def mknod(path: Path, kind, major: int, minor: int):
    try:
        os.mknod(path, 0o644 | kind, os.makedev(major, minor))
    except PermissionError:
        pytest.skip("mknod needs CAP_MKNOD")


def unix_socket(path: Path):
    s = socket.socket(socket.AF_UNIX)
    s.bind(str(path))
    return s


def make_node(path: Path, kind: str):
    """Make path a node of this kind; a socket is returned, to be closed (its node stays)."""
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "socket":
        return unix_socket(path)
    elif kind == "block device":
        mknod(path, stat.S_IFBLK, 7, 0)  # a loop device node, never opened
    elif kind == "folder":
        path.mkdir()
    elif kind == "link to a fifo":
        os.mkfifo(path.with_name("pipe"))
        os.symlink("pipe", path)
    elif kind == "loop":
        os.symlink(path.name, path)
    elif kind == "/dev/full":
        os.symlink("/dev/full", path)
    else:
        assert kind == "full node", kind
        mknod(path, stat.S_IFCHR, 1, 7)
    return None


def no_temporaries(*folders):
    for folder in folders:
        assert not [p.name for p in Path(folder).iterdir() if p.name.startswith(".")], folder


# --- write_paths ------------------------------------------------------------------------------

def test_regular_files_are_replaced_whole_and_keep_their_mode(tmp_path):
    old = tmp_path / "old.txt"
    old.write_text("old\n")
    old.chmod(0o600)
    assert write_paths({old: "new\n", tmp_path / "new.bin": b"\x00\x01"}) == [old, tmp_path / "new.bin"]
    assert old.read_text() == "new\n" and stat.S_IMODE(old.stat().st_mode) == 0o600
    assert stat.S_IMODE((tmp_path / "new.bin").stat().st_mode) == 0o644
    no_temporaries(tmp_path)


def test_each_file_is_fsynced_before_its_rename(tmp_path, monkeypatch):
    events = []
    real_fsync, real_replace = os.fsync, os.replace
    monkeypatch.setattr(files.os, "fsync", lambda fd: (events.append("fsync"), real_fsync(fd))[1])
    monkeypatch.setattr(files.os, "replace", lambda a, b: (events.append("replace"), real_replace(a, b))[1])
    write_paths({tmp_path / "a": "a", tmp_path / "b": "b"})
    assert events[:4] == ["fsync", "fsync", "replace", "replace"]  # then the folder's own fsync


@pytest.mark.parametrize("how", ["relative", "absolute", "chain", "dangling", "other folder"])
def test_a_symlink_is_followed_and_its_target_replaced_in_its_own_folder(tmp_path, monkeypatch, how):
    (tmp_path / "elsewhere").mkdir()
    target = tmp_path / "elsewhere" / "target.csv"
    if how != "dangling":
        target.write_text("old\n")
    link = tmp_path / "out.csv"
    if how == "relative":
        os.symlink("elsewhere/target.csv", link)
    elif how == "absolute" or how == "dangling":
        os.symlink(target, link)
    elif how == "chain":
        os.symlink("elsewhere/target.csv", tmp_path / "hop")
        os.symlink("hop", link)
    else:
        (tmp_path / "sub").mkdir()
        link = tmp_path / "sub" / "out.csv"
        os.symlink("../elsewhere/target.csv", link)
    renames = []
    real_replace = os.replace
    monkeypatch.setattr(files.os, "replace", lambda a, b: (renames.append((a, b)), real_replace(a, b))[1])
    write_paths({link: "new\n"})
    assert os.path.islink(link) and target.read_text() == "new\n" and link.read_text() == "new\n"
    assert [(Path(a).parent, Path(b)) for a, b in renames] == [(target.parent, target)]
    no_temporaries(tmp_path, target.parent, link.parent)


def test_a_link_loop_and_a_dangling_link_into_no_folder_are_refused(tmp_path):
    os.symlink("b", tmp_path / "a")
    os.symlink("a", tmp_path / "b")
    os.symlink("self", tmp_path / "self")
    os.symlink("missing/x.csv", tmp_path / "nowhere")
    before = kinds(tmp_path)
    for name, word in (("a", "loop"), ("self", "loop"), ("nowhere", "does not exist"),
                       ("a/x.csv", "Too many levels of symbolic links")):
        with pytest.raises(FileError) as info:
            write_paths({tmp_path / "fine.txt": "x", tmp_path / name: "x"})
        assert info.value.status == 2 and word in str(info.value), str(info.value)
    assert kinds(tmp_path) == before


def test_character_devices_are_written_in_place(tmp_path):
    """/dev/null stays a device; a copy of it (the issue's `mknod /tmp/n c 1 3`) too."""
    node = tmp_path / "n"
    mknod(node, stat.S_IFCHR, 1, 3)
    os.symlink("/dev/null", tmp_path / "to-null")
    write_paths({node: "x" * 100000, Path("/dev/null"): b"y", tmp_path / "to-null": "z",
                 tmp_path / "plain.txt": "kept"})
    assert stat.S_ISCHR(os.lstat(node).st_mode) and stat.S_ISCHR(os.lstat("/dev/null").st_mode)
    assert os.path.islink(tmp_path / "to-null") and (tmp_path / "plain.txt").read_text() == "kept"
    no_temporaries(tmp_path)


def test_dev_full_is_enospc_and_nothing_is_committed(tmp_path):
    node = tmp_path / "full"
    mknod(node, stat.S_IFCHR, 1, 7)
    (tmp_path / "a.txt").write_text("old a\n")
    os.symlink("/dev/full", tmp_path / "to-full")
    for full in (node, tmp_path / "to-full", Path("/dev/full")):
        before = kinds(tmp_path)
        with pytest.raises(FileError) as info:
            write_paths({tmp_path / "a.txt": "new a\n", full: "data\n", tmp_path / "b.txt": "b"})
        assert info.value.status == 1 and info.value.errno == errno.ENOSPC
        assert "No space left on device" in str(info.value) and str(full) in str(info.value)
        assert kinds(tmp_path) == before  # a.txt untouched, no b.txt, no temporaries
    assert stat.S_ISCHR(os.lstat(node).st_mode) and stat.S_ISCHR(os.lstat("/dev/full").st_mode)


@pytest.mark.parametrize("kind", ["fifo", "socket", "block device", "folder", "link to a fifo"])
def test_fifos_sockets_block_devices_and_folders_are_refused(tmp_path, alarm, kind):
    path = tmp_path / "out.csv"
    keep = make_node(path, kind)
    (tmp_path / "other.txt").write_text("old\n")
    before = kinds(tmp_path)
    for check in (lambda: check_output(path), lambda: write_paths({tmp_path / "other.txt": "new", path: "x"})):
        with pytest.raises(FileError) as info:
            check()
        message = str(info.value)
        assert info.value.status == 2 and "\n" not in message and str(path) in message, message
        assert {"fifo": "FIFO", "socket": "socket", "block device": "block device", "folder": "folder",
                "link to a fifo": "FIFO"}[kind] in message, message
    assert kinds(tmp_path) == before
    if keep:
        keep.close()


def test_a_parent_that_is_a_file_is_refused_and_missing_folders_are_made(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(FileError) as info:
        write_paths({tmp_path / "file" / "sub" / "x.csv": "x"})
    assert info.value.status == 2 and "not a folder" in str(info.value)
    write_paths({tmp_path / "new" / "deeper" / "x.csv": "x"})
    assert (tmp_path / "new" / "deeper" / "x.csv").read_text() == "x"


def test_the_same_file_twice_is_refused(tmp_path):
    os.symlink("a.csv", tmp_path / "b.csv")
    with pytest.raises(FileError, match="the same file"):
        write_paths({tmp_path / "a.csv": "1", tmp_path / "b.csv": "2"})
    assert not (tmp_path / "a.csv").exists()


def test_a_writer_that_fails_midway_leaves_nothing(tmp_path):
    (tmp_path / "a.txt").write_text("old\n")
    before = kinds(tmp_path)

    def half(fh):
        fh.write(b"half of it")
        raise OSError(errno.EIO, "Input/output error")

    with pytest.raises(FileError) as info:
        write_paths({tmp_path / "a.txt": "new\n", tmp_path / "b.txt": half})
    assert info.value.status == 1 and "Input/output error" in str(info.value) and "b.txt" in str(info.value)
    assert kinds(tmp_path) == before


def test_a_streaming_writer_reaches_files_and_devices(tmp_path):
    def stream(fh):
        for k in range(1000):
            fh.write(f"{k}\n".encode())

    write_paths({tmp_path / "s.csv": stream, Path("/dev/null"): stream})
    assert (tmp_path / "s.csv").read_text().splitlines()[-1] == "999"


# Permissions and size limits need a process of their own: root ignores a folder's mode
# unless it drops CAP_DAC_OVERRIDE (setpriv), and RLIMIT_FSIZE makes write() fail with EFBIG.
CHILD = """
import sys
from pathlib import Path
from gen_rp.files import FileError, write_files
try:
    write_files({"a.txt": "new a\\n", "b.txt": "b" * 100000}, Path(sys.argv[1]))
except FileError as exc:
    print(exc.status, exc.errno, exc)
"""


def _child(args, limit=None, obey_modes=False, cwd=None):
    if obey_modes and os.geteuid() == 0:
        if not shutil.which("setpriv"):
            pytest.skip("root without setpriv ignores folder permissions")
        args = ["setpriv", "--bounding-set=-dac_override,-dac_read_search", *args]

    def setup():
        if limit is not None:
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # EFBIG, not a kill
            resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return subprocess.run(args, capture_output=True, text=True, preexec_fn=setup, cwd=cwd, timeout=120)


def test_a_read_only_folder_is_status_1_and_untouched(tmp_path):
    out = tmp_path / "ro"
    out.mkdir()
    (out / "a.txt").write_text("old a\n")
    out.chmod(0o555)
    before = kinds(out)
    res = _child([sys.executable, "-c", CHILD, str(out)], obey_modes=True)
    assert res.returncode == 0, res.stderr
    status, code, message = res.stdout.split(" ", 2)
    assert (int(status), int(code)) == (1, errno.EACCES) and "Permission denied" in message
    assert kinds(out) == before
    out.chmod(0o755)


def test_a_file_too_large_for_the_limit_is_status_1_and_nothing_committed(tmp_path):
    (tmp_path / "a.txt").write_text("old a\n")
    before = kinds(tmp_path)
    res = _child([sys.executable, "-c", CHILD, str(tmp_path)], limit=50000)
    status, code, message = res.stdout.split(" ", 2)
    assert (int(status), int(code)) == (1, errno.EFBIG), res.stdout + res.stderr
    assert kinds(tmp_path) == before


def test_write_files_makes_its_folder_and_follows_a_linked_folder(tmp_path):
    (tmp_path / "real").mkdir()
    os.symlink("real", tmp_path / "linked")
    write_files({"x.h": "x"}, tmp_path / "linked")
    write_files({"y.h": "y"}, tmp_path / "made" / "here")
    assert (tmp_path / "real" / "x.h").read_text() == "x" and os.path.islink(tmp_path / "linked")
    assert (tmp_path / "made" / "here" / "y.h").read_text() == "y"


# --- through the command lines -----------------------------------------------------------------

def gen_rp(argv, capsys):
    return run_cli(argv), capsys.readouterr().err


@pytest.fixture
def out(tmp_path, monkeypatch):
    """out/ with an earlier rp2.h and rp2.c."""
    monkeypatch.chdir(tmp_path)
    d = tmp_path / "out"
    d.mkdir()
    (d / "rp2.h").write_text("earlier header\n")
    (d / "rp2.c").write_text("earlier source\n")
    return d


@pytest.mark.parametrize("kind,status,word", [
    ("fifo", 2, "FIFO"), ("socket", 2, "socket"), ("folder", 2, "folder"), ("loop", 2, "loop"),
    ("/dev/full", 1, "No space left on device"), ("full node", 1, "No space left on device"),
])
def test_gen_rp_out_refuses_or_fails_with_one_line_and_writes_nothing(out, capsys, alarm, kind, status, word):
    c = out / "rp2.c"
    c.unlink()
    keep = make_node(c, kind)
    before = kinds(out.parent)
    code, err = gen_rp(["--links", "2", "--out", "out"], capsys)
    line = one_line(err)
    assert code == status and line.startswith("gen-rp: error: cannot write ") and word in line, line
    assert kinds(out.parent) == before
    if keep:
        keep.close()


def test_gen_rp_out_follows_links_and_writes_devices_in_place(out, capsys):
    (out.parent / "kept").mkdir()
    (out / "rp2.h").unlink()
    os.symlink("../kept/header.h", out / "rp2.h")
    (out / "rp2.c").unlink()
    mknod(out / "rp2.c", stat.S_IFCHR, 1, 3)
    code, err = gen_rp(["--links", "2", "--out", "out", "-q"], capsys)
    assert code == 0, err
    assert os.path.islink(out / "rp2.h") and "#define rp2_NDOF" in (out.parent / "kept" / "header.h").read_text()
    assert stat.S_ISCHR(os.lstat(out / "rp2.c").st_mode)
    no_temporaries(out, out.parent / "kept")


def test_gen_rp_out_in_a_read_only_folder_is_status_1(tmp_path):
    out = tmp_path / "ro"
    out.mkdir()
    out.chmod(0o555)
    res = _child([sys.executable, "-m", "gen_rp", "--links", "1", "--out", str(out)], obey_modes=True)
    assert res.returncode == 1 and "Permission denied" in one_line(res.stderr), res.stderr
    assert list(out.iterdir()) == []
    out.chmod(0o755)


def _simulate(argv, capsys):
    return gen_rp(["simulate", "--links", "1", "--duration", "0.01", "--no-plot", "-q", *argv], capsys)


def test_simulate_csv_to_a_character_device_keeps_the_device(tmp_path, capsys):
    """The issue's repro: `mknod /tmp/n c 1 3; gen-rp simulate --csv /tmp/n` made n a file."""
    node = tmp_path / "n"
    mknod(node, stat.S_IFCHR, 1, 3)
    code, err = _simulate(["--csv", str(node)], capsys)
    assert code == 0, err
    assert stat.S_ISCHR(os.lstat(node).st_mode)


@pytest.mark.parametrize("kind,status,word", [("fifo", 2, "FIFO"), ("socket", 2, "socket"),
                                              ("full node", 1, "No space left on device")])
def test_simulate_csv_refuses_or_fails_with_one_line(tmp_path, capsys, alarm, kind, status, word):
    path = tmp_path / "s.csv"
    keep = make_node(path, kind)
    before = kinds(tmp_path)
    code, err = _simulate(["--csv", str(path)], capsys)
    line = one_line(err)
    assert code == status and word in line, line
    assert kinds(tmp_path) == before
    if keep:
        keep.close()


def test_simulate_csv_through_a_symlink_keeps_the_link(tmp_path, capsys):
    (tmp_path / "data").mkdir()
    os.symlink("data/run.csv", tmp_path / "s.csv")
    code, err = _simulate(["--csv", str(tmp_path / "s.csv")], capsys)
    assert code == 0, err
    assert os.path.islink(tmp_path / "s.csv") and (tmp_path / "data" / "run.csv").read_text().startswith("t,")
    no_temporaries(tmp_path, tmp_path / "data")


@pytest.mark.slow
def test_compare_out_with_a_fifo_is_refused_without_blocking(tmp_path):
    """gen-rp compare writes its table through write_files: a FIFO compare.csv stays a FIFO
    and no table is written.  (Its status is compare's: 1 today, 2 once it reads FileError.)"""
    out = tmp_path / "cmp"
    out.mkdir()
    os.mkfifo(out / "compare.csv")
    res = subprocess.run([sys.executable, "-m", "gen_rp", "compare", "--links", "1", "--methods",
                          "gibbs-appell", "--states", "2", "--repeat", "1", "--out", str(out)],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode in (1, 2) and "FIFO" in res.stderr.strip().splitlines()[-1], res.stderr
    assert stat.S_ISFIFO(os.lstat(out / "compare.csv").st_mode)
    assert not [p for p in out.iterdir() if p.name.startswith("compare.") and p.name != "compare.csv"]
    no_temporaries(out)
