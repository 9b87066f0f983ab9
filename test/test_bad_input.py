"""Bad input, every sub-command: one line on stderr, exit status 2, no traceback, no output.

One table of cases by category: numbers out of their physical range (U*, r, chi, U*_ref),
not finite or absurd (step counts, tolerances, orders), output paths that cannot be
written (missing folders, folders, unknown image formats, empty names), logs that are
not readable MCAP or do not hold what a command needs, replay options (topic names,
remaps, rates, times) and the node's start-up configuration (log path, types, rcl
arguments, parameter files). The CLI runs in this process (its ``main``), the node as
the installed ``sim``.
"""
from __future__ import annotations

import random
import subprocess
import sys
from pathlib import Path

import pytest

import harvester_sim.cli.main as cli_main
from _option_table import UNWRITABLE, rows
from _runlog import write_run_log
from harvester_sim.cli.main import main

TOO_BIG, TOO_SMALL = "1e308", "1e-300"


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """Logs and paths the cases refer to, by name."""
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    from harvester_sim.logs import McapLogger

    base = tmp_path_factory.mktemp("bad")
    good = base / "good.mcap"
    write_run_log(good, [(7.0, 400)], record_every=10, omega_alpha=10.0)
    empty_states = base / "empty_states.mcap"
    with McapLogger(empty_states, {"model": "both"}) as log:
        for model in ("nfom", "nrom"):
            for i in range(20):
                log.write(f"/{model}/state", JointState(), i * 1000)
    garbage = base / "garbage_payload.mcap"
    with McapLogger(garbage, {}) as log:
        log.add_channel("/voltage", "std_msgs/msg/Float64")
        log.write_serialized("/voltage", b"\x00\x01", 0)               # 2 bytes, not a Float64
        log.write_serialized("/voltage", b"\x00\x01\x00\x00" + bytes(9), 1)   # one byte long
    voltage = base / "voltage.mcap"
    with McapLogger(voltage, {}) as log:
        log.write("/voltage", Float64(data=1.0), 0)
    noise = base / "noise.mcap"
    rng = random.Random(1)
    noise.write_bytes(good.read_bytes()[:8] + bytes(rng.randrange(256) for _ in range(3000)))
    text = base / "text.mcap"
    text.write_text("hello")
    split = base / "split"
    split.mkdir()
    for i in range(2):
        (split / f"split_{i}.mcap").write_bytes(good.read_bytes())
    (base / "nolog").mkdir()
    (base / "afile").write_text("")
    bad_yaml = base / "bad.yaml"
    bad_yaml.write_text("harvester_sim:\n  ros__parameters:\n    u_star: [\n")
    bad_bag = base / "bad_bag"                 # a bag folder whose metadata.yaml is broken
    bad_bag.mkdir()
    (bad_bag / "metadata.yaml").write_text("rosbag2_bagfile_information:\n"
                                           "  relative_file_paths: [\n  - a\n")
    (bad_bag / "bad_bag_0.mcap").write_bytes(good.read_bytes())
    no_case = base / "no_case.mcap"            # inputs recorded, the case record not
    with McapLogger(no_case, {"model": "nfom"}) as log:
        log.write("/inputs", JointState(), 0)
        log.write("/state", JointState(), 0)
    empty_params, flat_params = base / "empty.yaml", base / "flat.yaml"
    empty_params.write_text("")
    flat_params.write_text("just a string\n")
    wing = Path(__file__).resolve().parents[1] / "config" / "wind_tunnel_wing.yaml"
    return {"wing": wing, "bad_bag": bad_bag, "no_case": no_case, "empty_params": empty_params,
            "flat_params": flat_params,"good": good, "empty_states": empty_states, "garbage": garbage,
            "voltage": voltage, "noise": noise, "text": text, "split": split,
            "nolog": base / "nolog", "afile": base / "afile", "dir": base,
            "missing": base / "missing.mcap", "bad_yaml": bad_yaml,
            "nowhere": base / "no" / "such" / "out.png"}


# (arguments, a word of the message); {name} is a path from ``files``
CLI_CASES = [
    # numbers outside the model's range, not finite, absurd
    ("modes --u-star 1e308", "--u-star"), ("modes --u-star 1e-300", "--u-star"),
    ("modes --u-star 0", "--u-star"), ("modes --u-star -2", "--u-star"),
    ("modes --u-star nan", "--u-star"), ("modes --u-star inf", "--u-star"),
    ("modes --u-star abc", "invalid float"), ("modes --r 0", "--r"),
    (f"modes --r {TOO_BIG}", "--r"), (f"modes --r {TOO_SMALL}", "--r"),
    ("modes --chi -1", "--chi"), ("modes --chi inf", "--chi"),
    ("modes --mounting wing", "mounting"),
    ("branch --u-star 6 inf", "--u-star"), (f"branch --u-star {TOO_BIG}", "--u-star"),
    ("branch --u-from nan", "--u-from"),
    ("flutter --u-max inf", "--u-max"), ("flutter --u-min -inf", "--u-min"),
    ("flutter --u-min 8 --u-max 6", "below --u-max"), ("flutter --mounting wing", "mounting"),
    ("lco --dt 5", "--dt"), ("lco --dt 0", "--dt"), ("lco --dt nan", "--dt"),
    ("lco --block-steps 0", "--block-steps"), ("lco --block-steps 1000000000", "--block-steps"),
    ("lco --block-steps inf", "invalid int"), ("lco --max-blocks 0", "--max-blocks"),
    ("lco --tol 0", "--tol"), ("lco --floor nan", "--floor"),
    (f"lco --u-star {TOO_BIG}", "--u-star"), ("lco --r 0.0001", "--r"),
    ("lco --model nrom --u-ref inf", "--u-ref"), ("lco --compare", "--compare"),
    (f"lco --method shooting --u-star {TOO_BIG}", "--u-star"),
    ("power-map --chi 0.2 inf", "--chi"), ("power-map --r 0", "--r"),
    ("power-map --workers 0", "--workers"), ("power-map --u-star 25", "--u-star"),
    (f"rom-table --u-star {TOO_BIG}", "--u-star"), ("rom-table --u-ref nan", "--u-ref"),
    ("basis-table --basis bogus", "bogus"), ("basis-table --u-ref 0", "--u-ref"),
    ("rom-linear --u-star inf", "--u-star"), ("coupling-table --order 99", "--order"),
    ("coupling-table --order -1", "--order"), (f"rom-voltage --u-ref {TOO_BIG}", "--u-ref"),
    ("branch-lco --to nan", "--to"), ("branch-lco --to inf", "--to"),
    (f"branch-lco --to {TOO_BIG}", "--to"), ("branch-lco --parameter r --to 0", "--to"),
    ("branch-lco --parameter chi --to -1", "--to"), ("branch-lco --max-step 0", "--max-step"),
    ("branch-lco --to 6.0", "below the Hopf point"),
    # output paths, checked before the work
    ("power-map --plot {nowhere}", "does not exist"), ("power-map --plot {dir}", "is a folder"),
    ("power-map --plot {dir}/map.txt", "image format"), ("power-map --plot ''", "file name"),
    ("power-map --out {dir}", "folder"), ("power-map --out {nowhere}", "does not exist"),
    ("branch-lco --plot {dir}", "folder"), ("branch-lco --plot {nowhere}", "does not exist"),
    ("compare {good} --plot {dir}", "folder"), ("compare {good} --plot {nowhere}", "does not exist"),
    ("paper --out ''", "folder name"), ("paper --out {afile}", "is a file"),
    ("paper --out {dir} --dask ''", "--dask"),
    # logs that are not readable, or hold the wrong thing
    ("info {missing}", "cannot read"), ("info {text}", "is not an MCAP file"),
    ("info {noise}", "not a readable MCAP file"), ("info {nolog}", "without an MCAP log"),
    ("info {split}", "split into 2 files"), ("compare {missing}", "cannot read"),
    ("compare {noise}", "not a readable MCAP file"),
    ("compare {empty_states}", "positions of a full state"),
    ("compare {voltage}", "no /state"),
    ("replay {missing}", "cannot read"), ("replay {noise}", "not a readable MCAP file"),
    ("resimulate {missing}", "cannot read"), ("resimulate {noise}", "not a readable MCAP file"),
    ("resimulate {good}", "no /inputs topic"), ("resimulate {good} --tolerance -1", "--tolerance"),
    ("resimulate {good} --tolerance nan", "--tolerance"),
    # replay options
    ("replay {good} --rate inf", "--rate"), ("replay {good} --rate -1", "--rate"),
    ("replay {good} --rate nan", "--rate"), ("replay {good} --clock inf", "--clock"),
    ("replay {good} --clock 0", "--clock"), ("replay {good} --wait nan", "--wait"),
    ("replay {good} --wait inf", "--wait"), ("replay {good} --start inf", "--start"),
    ("replay {good} --start -1", "--start"), ("replay {good} --duration inf", "--duration"),
    ("replay {good} --duration 0", "--duration"), ("replay {good} --start 1e6", "no playable"),
    ("replay {good} --topics '/nfom/volt age'", "not a valid topic name"),
    ("replay {good} --topics /nothing", "no logged topic matches"),
    ("replay {good} --remap '/nfom/voltage:=/bad name'", "not a valid topic name"),
    ("replay {good} --remap /nfom/voltage:=/1v", "not a valid topic name"),
    ("replay {good} --remap /nfom/voltage=/v", "old:=new"),
    ("replay {good} --remap /nothing:=/v", "not a logged topic"),
    ("replay {good} --remap /nfom/voltage:=/x --remap /nfom/state:=/x", "on one topic /x"),
    ("replay {good} --clock --remap /nfom/voltage:=/clock", "on /clock"),
    ("replay {garbage}", "2 messages on /voltage do not deserialise"),
    # gusts and turbulence: gust-response, lco --gust
    ("gust-response --u-star 7", "at or above the flutter boundary"),
    ("gust-response --u-star inf", "--u-star"), (f"gust-response --amplitude {TOO_BIG}", "--amplitude"),
    ("gust-response --amplitude nan", "--amplitude"), ("gust-response --gust sine --k 0", "--k"),
    ("gust-response --gust sine --k inf", "--k"), ("gust-response --duration 0", "--duration"),
    ("gust-response --duration 1e12", "--duration"), ("gust-response --duration 1e6", "steps"),
    ("gust-response --dt 5", "--dt"), ("gust-response --gust wind", "invalid choice"),
    ("gust-response --gust dryden --intensity -1", "--intensity"),
    ("gust-response --gust dryden --intensity 5", "--intensity"),
    ("gust-response --gust dryden --length-scale 0", "--length-scale"),
    ("gust-response --gust dryden --seed -1", "--seed"),
    ("gust-response --model nrom --basis bogus", "bogus"),
    ("gust-response --plot {nowhere}", "does not exist"), ("gust-response --out {dir}", "folder"),
    ("lco --gust dryden --intensity inf", "--intensity"), ("lco --gust dryden --duration 0", "--duration"),
    ("lco --gust dryden --duration 1e8", "steps"), ("lco --gust dryden --settle -1", "--settle"),
    ("lco --gust dryden --bins 0", "--bins"), ("lco --gust dryden --bins 100000000", "--bins"),
    ("lco --gust dryden --compare --model nrom", "--compare"),
    ("lco --gust dryden --plot {dir}/turb.txt", "image format"),
    # flap feedback: flutter --flap-feedback, flap-gain
    ("flutter --flap-feedback xi", "STATE=GAIN"), ("flutter --flap-feedback bogus=1", "bogus"),
    ("flutter --flap-feedback xi=inf", "gain of xi"),
    ("flutter --flap-feedback xi=1 --sample-rate 0", "--sample-rate"),
    ("flutter --flap-feedback xi=1 --delay 2", "--delay"),
    ("flutter --flap-feedback xi=1 --omega-alpha inf", "--omega-alpha"),
    ("flap-gain --state bogus", "bogus"), ("flap-gain --state xi", "--max-flap-moment"),
    ("flap-gain --state xi --max-flap-moment -1", "--max-flap-moment"),
    ("flap-gain --state xi --max-flap-moment nan", "--max-flap-moment"),
    ("flap-gain --state xi --k-min 1 --k-max 0", "k_max > k_min"),
    ("flap-gain --state xi --k-min -1 --k-max 1e9", "--k-max"),
    ("flap-gain --state xi --k-min -1 --k-max 1 --n-scan 2", "--n-scan"),
    ("flap-gain --state xi --k-min -1 --k-max 1 --n-scan 100000000", "--n-scan"),
    ("flap-gain --state xi --k-min -1 --k-max 1 --lco-u-star inf", "--lco-u-star"),
    ("flap-gain --state xi --k-min -1 --k-max 1 --u-min 9 --u-max 5", "below --u-max"),
    # optimum-load
    ("optimum-load --u-star inf", "--u-star"), ("optimum-load --chi 0", "chi > 0"),
    ("optimum-load --chi -1", "--chi"), ("optimum-load --mounting none", "needs a harvester"),
    ("optimum-load --mounting wing", "mounting"), ("optimum-load --bounds 10 1", "low < high"),
    ("optimum-load --bounds 1e-9 1e9", "--bounds"), ("optimum-load --r-start 1e6", "--r-start"),
    ("optimum-load --tolerance 0", "--tolerance"), ("optimum-load --tolerance 2", "--tolerance"),
    ("optimum-load --span 1", "--span"), ("optimum-load --points 0", "--points"),
    ("optimum-load --points 1000000", "--points"),
    # pictures of a log: animate, snapshot
    ("animate {good} --out {dir}/run.gif --fps 0", "--fps"),
    ("animate {good} --out {dir}/run.gif --fps 1e9", "--fps"),
    ("animate {good} --out {dir}/run.gif --speed nan", "--speed"),
    ("animate {good} --out {dir}/run.gif --from nan", "--from"),
    ("animate {good} --out {dir}/run.gif --from 0.2 --to 0.1", "after --from"),
    ("animate {good} --out {dir}/run.txt", ".gif or .mp4"), ("animate {good} --out {dir}", "folder"),
    ("animate {good} --out {nowhere}", "does not exist"), ("animate {missing} --out {dir}/r.gif", "cannot read"),
    ("snapshot {good} --at nan --out {dir}/f.png", "--at"),
    ("snapshot {good} --at 1e9 --out {dir}/f.png", "nothing between"),
    ("snapshot {good} --at 1 --out {dir}/f.gif", ".png"),
    ("snapshot {good} --at 1 --out {dir}/f.png --window inf", "--window"),
    ("snapshot {noise} --at 1 --out {dir}/f.png", "not a readable MCAP file"),
    # view (refused before it starts a server)
    ("view --port 70000", "--port"), ("view --host ''", "--host"), ("view bogus", "--ros-args"),
    ("nosuchcommand", "invalid choice"),
    # issue 24, one row per class at least. An option accepted and silently ignored:
    ("flutter --sample-rate 50", "without --flap-feedback"),
    ("flutter --delay 0.5", "without --flap-feedback"),
    ("flutter --flap-feedback xi=1 --omega-alpha 5", "without --sample-rate or --delay"),
    ("flutter --u-star 7", "no effect on flutter"), ("lco --intensity 0.02", "without --gust"),
    ("lco --method shooting --tol 1e-4", "without --method march"),
    ("lco --gust dryden --max-blocks 3", "with --gust"), ("lco --basis flap", "--model nrom"),
    ("gust-response --k 0.2", "--gust sine"), ("gust-response --seed 3", "--gust dryden"),
    ("power-map --workers 2 --dask tcp://127.0.0.1:1", "with --dask"),
    ("branch-lco --parameter r --to 2 --no-switch", "--parameter u_star"),
    ("flap-gain --state xi --k-min -1 --k-max 1 --lco-u-star 8", "--max-flap-moment"),
    # repeated, unbounded or signed-zero values, unknown names (the closest named)
    ("flutter --flap-feedback xi=0.1 xi=0.2", "xi twice"),
    ("flutter --flap-feedback xi=1e9", "[-1000, 1000]"),
    ("flutter --flap-feedback xi=-0", "signed zero"), ("modes --chi -0", "signed zero"),
    ("modes --u-star 7 --u-star 8", "given twice"),
    ("replay {good} --remap /nfom/voltage:=/a --remap /nfom/voltage:=/b", "twice"),
    ("modes --ustar 7", "closest option: --u-star"),
    ("modes --mounting plnge", "closest: plunge"), ("flutte", "closest: flutter"),
    ("lco --model nrm", "closest: nrom"), ("basis-table --basis critical,secnd", "closest: second"),
    ("flutter --flap-feedback alpa=1", "closest: alpha"),
    ("flap-gain --state alpa", "closest: alpha"),
    # output paths root cannot write either
    ("compare {good} --plot /proc/x.png", "cannot write"),
    ("power-map --out /sys/x.csv", "cannot write"), ("paper --out /proc/report", "cannot write"),
    ("animate {good} --out /proc/x.gif", "cannot write"),
    ("snapshot {good} --at 1 --out /proc/f.png", "cannot write"),
    ("gust-response --plot /proc/x.png", "cannot write"),
    ("branch-lco --plot /sys/x.png", "cannot write"),
    ("lco --gust dryden --plot /proc/x.png", "cannot write"),
    # a wrong answer where a refusal is due; names rclpy would trip on; broken metadata.yaml
    ("resimulate {no_case}", "case record lacks"),
    ("view --node ''", "not a valid node name"), ("view --node a/b", "not a valid node name"),
    ("view --namespace /1a", "not a valid namespace"),
    ("info {bad_bag}", "line 3, column 3"), ("compare {bad_bag}", "line 3, column 3"),
    ("resimulate {bad_bag}", "line 3, column 3"), ("replay {bad_bag}", "line 3, column 3"),
    ("snapshot {bad_bag} --at 1 --out {dir}/f.png", "line 3, column 3"),
    ("animate {bad_bag} --out {dir}/r.gif", "line 3, column 3"),
]


NO_JSON = ("replay", "view", "nosuchcommand")
"""Commands without --json."""


def _argv(case: str, files: dict) -> list[str]:
    import shlex
    return shlex.split(case.format(**{k: str(v) for k, v in files.items()}))


@pytest.mark.parametrize("case, word", CLI_CASES, ids=[c for c, _ in CLI_CASES])
def test_cli_bad_input_is_one_line_and_exit_2(case, word, files, capsys):
    argv = _argv(case, files)
    try:                                       # --json too, where the command has it
        code = main(argv + ([] if argv[0] in NO_JSON else ["--json"]))
    except SystemExit as exc:                  # argparse's own errors exit from parse_args
        code = exc.code
    out, err = capsys.readouterr()
    assert code == 2, err
    assert out == ""
    assert len(err.strip().splitlines()) == 1, err
    assert word in err and "Traceback" not in err, err
    assert not any(Path(files["dir"]).glob("**/map.txt"))
    assert not any(Path(files["dir"]).glob("**/*.gif")) and not any(Path(files["dir"]).glob("f.*"))


TABLE = rows()


def _ran(args):
    return 99


@pytest.fixture(scope="module")
def checks_only():
    """The parser of every sub-command with each command's work replaced by ``_ran``: a row
    accepted reaches it (exit status 99), a row refused must be refused before it."""
    parser = cli_main.build_parser()
    for sub in parser.commands.values():
        sub.set_defaults(func=_ran)
    return parser


def test_the_table_covers_every_option_with_every_class():
    """Every option of every sub-command is declared (no "undeclared" row) and has its
    valid row; every value option its out-of-range, wrong-type and twice rows."""
    undeclared = [rid for rid, _, _ in TABLE if rid.endswith(": undeclared")]
    assert not undeclared, f"declare a range, choices or check (common.py): {undeclared}"
    parser = cli_main.build_parser()
    ids = {rid for rid, _, _ in TABLE}
    for command, sub in parser.commands.items():
        for action in sub.options:
            if not action.option_strings or action.dest == "help":
                continue
            rid = f"{command} {action.option_strings[-1]}"
            assert f"{rid} valid" in ids or f"{rid} unused" in ids, rid
            if action.nargs != 0 and not action.unused:
                assert f"{rid} twice" in ids, rid
            for need in action.needs:
                assert any(i.startswith(f"{rid} with") for i in ids), rid


@pytest.mark.parametrize("rid, argv, word", TABLE, ids=[r for r, _, _ in TABLE])
def test_every_option_from_the_parsers(rid, argv, word, files, checks_only, capsys, monkeypatch):
    """The generated table (test/_option_table.py): accepted rows reach the command;
    refused ones are one line, exit status 2, before any work and any file written."""
    monkeypatch.setattr(cli_main, "build_parser", lambda: checks_only)
    args = [a.format(**{k: str(v) for k, v in files.items()}) for a in argv]
    try:
        code = main(args)
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    if word is None:
        assert code == 99 and err == "", err
    else:
        assert code == 2, f"accepted: {' '.join(args)}"
        assert out == "" and len(err.strip().splitlines()) == 1, err
        assert word in err and "Traceback" not in err, err
    assert not any(Path(files["dir"]).glob("table-out*")) and not Path(UNWRITABLE).exists()


def test_the_real_process_prints_no_traceback(files):
    """The same through the installed console script (what an interpreter prints for an
    uncaught exception is on stderr too)."""
    script = Path(sys.prefix) / "bin" / "harvester-sim"
    for case in ("modes --u-star 1e308", "branch-lco --to nan", "info {noise}"):
        out = subprocess.run([str(script), *_argv(case, files)], capture_output=True,
                             text=True, timeout=120)
        assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1, out.stderr
        assert out.stdout == "" and "Traceback" not in out.stderr


# (ros arguments, a word of the message)
NODE_CASES = [
    (["-p", "log_path:=/nonexistent/dir/x.mcap"], "folder /nonexistent does not exist"),
    (["-p", "log_path:={dir}"], "exists already"),
    (["-p", "log_path:={good}"], "exists already"),
    (["-p", "log_path:={afile}/x.mcap"], "is not a folder"),
    (["-p", "u_star:=1e308"], "u_star"), (["-p", "u_star:=true"], "u_star"),
    (["-p", "r:=0.0"], "r"), (["-p", "mounting:=wing"], "mounting"),
    (["-p", "gust_model:=storm"], "none, dryden"), (["-p", "gust_seed:=-1"], "gust_seed"),
    (["-p", "command_timeout:=-0.5"], "command_timeout"),
    (["-p", "use_sim_time:=maybe"], "use_sim_time"),
    (["-p", "log_path:="], "parameter override rule"),
    (["-r", "__ns:=/1bad"], "remap rule"), (["--log-level", "bogus"], "log level"),
    (["--params-file", "{missing}"], "params file"),
    (["--params-file", "{bad_yaml}"], "params file"),
]


@pytest.mark.ros
@pytest.mark.parametrize("extra, word", NODE_CASES, ids=[" ".join(c) for c, _ in NODE_CASES])
def test_node_bad_configuration_is_one_line_and_exit_2(extra, word, files, ros_env, tmp_path):
    sim = Path(sys.prefix) / "bin" / "sim"
    args = [a.format(**{k: str(v) for k, v in files.items()}) for a in extra]
    if not any(a.startswith("log_path") for a in args):
        args = ["-p", "log_path:=''", *args]
    out = subprocess.run([str(sim), "--ros-args", *args], env=ros_env, cwd=tmp_path,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2, out.stdout + out.stderr
    lines = (out.stdout + out.stderr).strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sim: error: "), lines
    assert word in lines[0] and "Traceback" not in out.stderr
    assert not (tmp_path / "runs").exists()


# (program, its whole command line, a word of the message): what rcl would pass over
PROGRAM_CASES = [
    ("sim", ["-p", "u_star:=8.0"], "after --ros-args"),
    ("sim", ["--ros-args", "-p", "log_path:=''", "--", "extra"], "unrecognized arguments: extra"),
    ("sim", ["--ros-args", "-p", "log_path:=''", "--params-file", "{empty_params}"], "is empty"),
    ("sim", ["--ros-args", "-p", "log_path:=''", "--params-file", "{flat_params}"],
     "not a mapping of node sections"),
    ("sim", ["--ros-args", "-p", "log_path:=''", "-p", "chi:=-0.0"], "signed zero"),
    ("mppt", ["-p", "step:=0.5"], "after --ros-args"),
    ("mppt", ["--ros-args", "-p", "stepp:=0.5"], "closest: step"),
    ("mppt", ["--ros-args", "--params-file", "{empty_params}"], "is empty"),
    ("mppt", ["--ros-args", "-p", "target:=''"], "target"),
    ("mppt", ["--ros-args", "-p", "target:=1bad"], "target"),
    ("mppt", ["--ros-args", "-p", "use_sim_time:=maybe"], "use_sim_time"),
    ("flap_damper", ["extra"], "unrecognized arguments: extra"),
    ("flap_damper", ["--ros-args", "-p", "gainn:=0.3"], "closest: gain"),
    ("flap_damper", ["--ros-args", "-p", "gain:=5000.0"], "gain"),
    ("flap_damper", ["--ros-args", "-p", "gain:=-0.0"], "signed zero"),
    ("flap_damper", ["--ros-args", "-p", "target:=/1a"], "gives no valid topic"),
]


@pytest.mark.ros
@pytest.mark.parametrize("program, argv, word", PROGRAM_CASES,
                         ids=[f"{p} {' '.join(a)}" for p, a, _ in PROGRAM_CASES])
def test_node_programs_refuse_what_rcl_would_pass_over(program, argv, word, files, ros_env,
                                                       tmp_path):
    args = [a.format(**{k: str(v) for k, v in files.items()}) for a in argv]
    out = subprocess.run([str(Path(sys.prefix) / "bin" / program), *args], env=ros_env,
                         cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert out.returncode == 2, out.stdout + out.stderr
    lines = (out.stdout + out.stderr).strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{program}: error: "), lines
    assert word in lines[0] and ".c:" not in lines[0], lines[0]
    assert not (tmp_path / "runs").exists()


@pytest.mark.ros
def test_node_without_the_mcap_package_says_so_in_one_line(ros_env, tmp_path):
    """The colcon route without mcap: the default log cannot be written; one line, exit 2,
    no folder created; an empty log_path runs without it."""
    code = ("import sys; sys.modules['mcap'] = None; sys.modules['mcap.writer'] = None\n"
            "from harvester_sim.ros.node import main; sys.exit(main(sys.argv))")
    out = subprocess.run([sys.executable, "-c", code], env=ros_env, cwd=tmp_path,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2, out.stdout + out.stderr
    lines = (out.stdout + out.stderr).strip().splitlines()
    assert len(lines) == 1 and "needs the Python package mcap" in lines[0], lines
    assert "pip install mcap" in lines[0] and not (tmp_path / "runs").exists()
