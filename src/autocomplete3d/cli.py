"""Command line: one subcommand = one library call.

Each subcommand has an ``_add_<name>(subparsers)`` function that registers it and a
``_cmd_<name>(args) -> int`` that runs it. Heavy modules are imported inside the command
so that ``autocomplete3d --help`` starts fast.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Callable, Iterable

from autocomplete3d import __version__
from autocomplete3d.predict_logs import PREDICT_LEAST


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Each option's help ends with its default, unless it has none to show (``None``, or a
    flag's ``False``: the help says what happens without it)."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        if action.default is None or action.default is False:
            return action.help
        return super()._get_help_string(action)


class _Parser(argparse.ArgumentParser):
    """An argument parser whose help (and every subcommand's) shows the defaults."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", _HelpFormatter)
        super().__init__(*args, **kwargs)


def _number(cast: Callable[[str], float], *, above: float | None = None,
            at_least: float | None = None, below: float | None = None,
            at_most: float | None = None, rule: str | None = None) -> Callable[[str], float]:
    """An argparse ``type``: ``cast(text)``, finite and within the bounds given, else a usage
    error naming the rule (``rule``, or one written from the bounds) and the text."""
    kind = "an integer" if cast is int else "a number"
    rules = [f"{op} {v:g}" for op, v in ((">", above), (">=", at_least), ("<", below),
                                         ("<=", at_most)) if v is not None]
    if rule is None:
        rule = f"must be {kind}" + (f" {' and '.join(rules)}" if rules else "")
        if cast is int and rules == [">= 1"]:
            rule = "must be a positive integer"

    def parse(text: str) -> float:
        try:
            value = cast(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{rule}, got {text!r}") from None
        if not (math.isfinite(value) and (above is None or value > above)
                and (at_least is None or value >= at_least)
                and (below is None or value < below) and (at_most is None or value <= at_most)):
            raise argparse.ArgumentTypeError(f"{rule}, got {text!r}")
        return value

    parse.__name__ = cast.__name__
    return parse


_POSITIVE_INT = _number(int, at_least=1)
_NON_NEGATIVE_INT = _number(int, at_least=0)
_POSITIVE = _number(float, above=0)
_PORT = _number(int, at_least=1, at_most=65535)


def _add_dataset(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "dataset", help="generate datasets of simulated flights, export them",
        description="Datasets of simulated flights: 'dataset generate' writes one, "
                    "'dataset export' writes one as CSV or Parquet.")
    dsub = p.add_subparsers(dest="dataset_cmd", required=True)
    g = dsub.add_parser(
        "generate", help="generate simulated motions with their full truth",
        description="Simulated pilots fly random primitives; each motion is written with its "
                    "full truth (shape, pose, dimensions, direction, pilot).")
    g.add_argument("--n", type=_POSITIVE_INT, required=True, help="number of motions")
    g.add_argument("--seed", type=int, default=0, help="seed of everything generated")
    g.add_argument("--out", required=True, help="output directory")
    g.add_argument(
        "--balance",
        choices=["balanced", "thesis"],
        default="balanced",
        help="class balance: equal, or the thesis's 295 cylinder / 217 cone / 279 box",
    )
    g.add_argument("--workers", type=_POSITIVE_INT, default=1, help="parallel processes")
    g.add_argument(
        "--revolutions", type=_POSITIVE, nargs=2, metavar=("LOW", "HIGH"), default=(1.0, 1.25),
        help="range of revolutions each motion covers",
    )
    g.add_argument(
        "--family", choices=["project", "human", "autopilot", "mix"], default="project",
        help="who flies: the project's pilots, human-like or autopilot-like "
             "operators (sim/operators), or the three in turn",
    )
    g.add_argument(
        "--approach-share", type=_number(float, at_least=0, at_most=1), default=0.0,
        metavar="F",
        help="share of flights that take off, hover or fly to the object before the orbit "
             "(0: every flight starts on its orbit)",
    )
    g.set_defaults(func=_cmd_dataset_generate)
    e = dsub.add_parser(
        "export", help="write a dataset as CSV files (one per motion) or as Parquet",
        description="Write the dataset SRC (either layout) to a new directory: --csv as one "
                    "CSV per motion (schema version 1), --parquet as one samples.parquet.")
    e.add_argument("src", metavar="SRC", help="dataset directory to read")
    to = e.add_mutually_exclusive_group(required=True)
    to.add_argument("--csv", metavar="DIR", help="write one CSV per motion into DIR")
    to.add_argument("--parquet", metavar="DIR", help="write samples.parquet into DIR")
    e.set_defaults(func=_cmd_dataset_export)


def _cmd_dataset_export(args: argparse.Namespace) -> int:
    from autocomplete3d.dataset.io import export_dataset, load_dataset

    ds = load_dataset(args.src)
    for w in ds.warnings:
        print(f"warning: {w}", file=sys.stderr)
    out = export_dataset(ds, args.csv or args.parquet, "csv" if args.csv else "parquet")
    print(f"wrote {len(ds)} motions to {out}")
    return 0


def _cmd_dataset_generate(args: argparse.Namespace) -> int:
    from autocomplete3d.dataset.generate import GenerationConfig, generate_dataset

    generate_dataset(
        n=args.n, seed=args.seed, out=args.out, balance=args.balance, workers=args.workers,
        config=GenerationConfig(balance=args.balance, revolutions=tuple(args.revolutions),
                                family=args.family, approach_share=args.approach_share),
    )
    return 0


def _add_fly(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "fly", help="fly the simulated drone from a browser (first-person view)",
        description=(
            "Serve the first-person flying page on 127.0.0.1. With --study DIR the page runs "
            "the human study instead: the operator enters a participant id; each trial of "
            "their randomised, counterbalanced plan is flown manually and assisted (in the "
            "plan's order), each flight followed by a NASA-TLX form; everything is written "
            "to DIR as it happens, and reopening the page or restarting the server resumes "
            "at the next unfinished step. 'autocomplete3d study analyze DIR' builds the "
            "report."))
    p.add_argument("--port", type=_PORT, default=8765, help="port on 127.0.0.1")
    p.add_argument("--no-browser", action="store_true", help="do not open a browser")
    p.add_argument("--allow-origin", action="append", default=[], metavar="ORIGIN",
                   help="also accept the page from ORIGIN (e.g. http://10.0.0.5:8765 for a "
                        "headset over port forwarding); repeatable. Without it only the "
                        "server's own page may connect")
    p.add_argument("--seed", type=int, default=0, help="seed of the scene")
    p.add_argument("--primitives", type=_POSITIVE_INT, default=3, help="primitives in the scene")
    p.add_argument("--sim-rate-hz", type=_POSITIVE, default=60.0, help="fixed simulation rate")
    p.add_argument("--dead-zone", type=_number(float, at_least=0, below=0.5), default=0.08,
                   help="stick dead zone in [0, 0.5)")
    p.add_argument("--max-speed-mps", type=_POSITIVE, default=None,
                   help="speed at full stick (default: the vehicle's)")
    p.add_argument("--max-climb-mps", type=_POSITIVE, default=None,
                   help="climb at full stick (default: the vehicle's)")
    p.add_argument("--max-yaw-rate-radps", type=_POSITIVE, default=None,
                   help="yaw at full stick (default: the vehicle's)")
    p.add_argument("--input-timeout-s", type=_POSITIVE, default=0.5, help="input loss -> hover")
    p.add_argument("--record-dir", default="recordings", help="dataset directory of recordings")
    p.add_argument("--pilot", default="ui-pilot", help="pilot id written with recordings")
    p.add_argument("--model", default=None, metavar="MODEL",
                   help="classifier directory (autocomplete3d train); default: the shipped one")
    g = p.add_argument_group("human study")
    g.add_argument("--study", default=None, metavar="DIR",
                   help="run the human study in DIR (created if new, resumed otherwise)")
    g.add_argument("--study-trials", type=int, default=None, metavar="T",
                   help="trials per participant of a new study (default 5; an existing "
                        "study keeps its own)")
    g.add_argument("--study-seed", type=int, default=None, metavar="S",
                   help="seed of a new study's plans (default 0; an existing study keeps its "
                        "own)")
    g.add_argument("--study-revolutions", type=float, default=1.0, metavar="F",
                   help="fraction of the revolution to cover before a flight ends (1 is the "
                        "study's rule; smaller only to rehearse or test)")
    p.set_defaults(func=_cmd_fly)


def _cmd_fly(args: argparse.Namespace) -> int:
    from autocomplete3d.ui.server import serve
    from autocomplete3d.ui.session import FlySession, InputConfig, SessionConfig

    config = SessionConfig(
        seed=args.seed, n_primitives=args.primitives, sim_rate_hz=args.sim_rate_hz,
        record_dir=args.record_dir, pilot_id=args.pilot, model=args.model,
        threaded_assistant=True,
        input=InputConfig(dead_zone=args.dead_zone, max_speed_mps=args.max_speed_mps,
                          max_climb_mps=args.max_climb_mps,
                          max_yaw_rate_radps=args.max_yaw_rate_radps,
                          timeout_s=args.input_timeout_s),
    )
    if args.study is None:
        for name in ("study_trials", "study_seed"):
            if getattr(args, name) is not None:
                raise ValueError(f"--{name.replace('_', '-')} needs --study DIR")
        serve(FlySession(config), port=args.port, open_browser=not args.no_browser,
              allowed_origins=tuple(args.allow_origin))
        return 0
    from autocomplete3d.ui.study import StudyConfig, StudySession

    session = StudySession(StudyConfig(study_dir=args.study, seed=args.study_seed,
                                       n_trials=args.study_trials,
                                       revolutions=args.study_revolutions, session=config))
    serve(session, port=args.port, open_browser=not args.no_browser,
          allowed_origins=tuple(args.allow_origin))
    return 0


def _print_results(results: Iterable[dict], as_json: bool, format_row: Callable[[dict], str],
                   header: str = "") -> int:
    """Print each result as it comes (one JSON object per line, or a table row after
    ``header``, a file's error to stderr); 1 if any was an error, else 0."""
    import json

    status = 0
    if header and not as_json:
        print(header)
    for result in results:
        if "error" in result:
            status = 1
        if as_json:
            print(json.dumps(result), flush=True)
        elif "error" in result:
            sys.stdout.flush()  # the rows before it first, where both go to one terminal
            print(f"{result['file']}: error: {result['error']}", file=sys.stderr, flush=True)
        else:
            print(format_row(result), flush=True)
    return status


def _add_predict(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "predict",
        help="recognise the motion type of velocity logs (t,vx,vy,vz), streamed as if live",
        description=(
            "Stream each velocity log through the recogniser as if live. 'label' is what the "
            "recogniser committed to (null if it never did); 'probabilities' are those of the "
            "committing decision, else of the last decision, else of the samples seen so far "
            "classified at once."
        ),
    )
    p.add_argument("files", nargs="+", metavar="FILE", help="velocity logs (CSV t,vx,vy,vz)")
    p.add_argument("--json", action="store_true", help="one JSON object per file, per line")
    p.add_argument("--whole", action="store_true", help=(
        "classify each entire motion at once (with the model's geometric evidence, if it has "
        "any: three helix fits per file)"))
    p.add_argument("--model", default=None,
                   help="classifier directory (autocomplete3d train); default: the shipped one")
    p.add_argument(
        "--detector", default="turn", choices=["turn", "thesis"], help="change-point detector"
    )
    p.add_argument("--topic", default=None, help=_TOPIC_HELP)
    p.add_argument("--workers", type=_POSITIVE_INT, default=None, metavar="N", help=(
        "processes to spread the files over (default: one per usable CPU, when there are "
        f"at least {PREDICT_LEAST} files per process; 1: all in this process)"))
    p.set_defaults(func=_cmd_predict)


_TOPIC_HELP = ("the topic to read in ULog, bag and MCAP files that hold several (e.g. "
               "/mavros/local_position/odom, vehicle_local_position:1); ignored for CSV")


def _cmd_predict(args: argparse.Namespace) -> int:
    from autocomplete3d.per_file import json_fields
    from autocomplete3d.predict_logs import Abstention, predict_files

    results = predict_files(args.files, whole=args.whole, model=args.model,
                            detector=args.detector, workers=args.workers, topic=args.topic)

    def row(r: dict) -> str:
        p, why = r["probabilities"], r["abstention"]
        if why is Abstention.NO_DECISION:  # no decision of the recogniser to show
            probs = f"{'-':>8} {'-':>8} {'-':>8}"
        else:
            probs = f"{p['cylinder']:>8.3f} {p['cone']:>8.3f} {p['box']:>8.3f}"
        decided = "-" if r["decided_at"] is None else str(r["decided_at"])
        return (f"{r['file']:<40} {str(r['label'] or '(abstain)'):<10} {probs} {decided:>8} "
                f"{len(r['change_points']):>4}  {why.value if why else ''}").rstrip()

    header = (
        f"{'file':<40} {'label':<10} {'cylinder':>8} {'cone':>8} {'box':>8} {'decided':>8} "
        f"{'cps':>4}  note"
    )
    if args.json:
        results = (json_fields(r) for r in results)
    return _print_results(results, args.json, row, header)


def _add_complete(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "complete", help="fit partial motions (position logs t,x,y,z) and complete their orbits",
        description=(
            "Fit each position log's partial motion with a placed helix of its shape and "
            "continue it from the last sample for --revolutions. 'reliable' says whether the "
            "fit can be trusted; the table says why not."))
    p.add_argument("files", nargs="+", metavar="FILE", help="position logs (CSV t,x,y,z)")
    p.add_argument("--json", action="store_true", help="one JSON object per file, per line")
    p.add_argument("--shape", choices=["cylinder", "cone", "box"], default=None,
                   help="motion type (default: picked from the positions, its probabilities "
                        "in the JSON line's shape_probabilities)")
    p.add_argument("--revolutions", type=_number(float, above=0, at_most=100), default=1.0,
                   help="revolutions to complete")
    p.add_argument("--topic", default=None, help=_TOPIC_HELP)
    p.add_argument("--axis", type=_axis_vector, default=None, metavar="X,Y,Z", help=(
        "the circled object's axis, if known (e.g. 0,0,1 for an upright tower): the fit's "
        "tilt prior is centred on it, tightly, instead of loosely on the vertical"))
    p.set_defaults(func=_cmd_complete)


def _axis_vector(text: str):
    import numpy as np

    try:
        v = np.array([float(c) for c in text.split(",")])
    except ValueError:
        v = np.array([])
    if v.shape != (3,) or not np.all(np.isfinite(v)) or not np.linalg.norm(v) > 0:
        raise argparse.ArgumentTypeError(f"must be three numbers X,Y,Z, not all 0, got {text!r}")
    return v / np.linalg.norm(v)


def _cmd_complete(args: argparse.Namespace) -> int:
    from autocomplete3d.complete_logs import complete_files
    from autocomplete3d.per_file import json_fields

    results = complete_files(args.files, args.shape, revolutions=args.revolutions,
                             axis=args.axis, topic=args.topic)

    def row(r: dict) -> str:
        path = r["file"]
        size = r["params"].get("radius_m", None)
        if size is None:
            size = 0.5 * (r["params"]["half_size_a_m"] + r["params"]["half_size_b_m"])
        note = "yes" if r["reliable"] else f"no: {r['reason']}"
        shape = r["shape"]
        if "shape_probabilities" in r:  # picked: how sure
            shape = f"{shape} {r['shape_probabilities'][shape]:.2f}"
        return (f"{path:<28} {shape:<13} {size:8.2f} {r['params']['climb_per_rev_m']:9.2f} "
                f"{r['rmse']:7.3f} {len(r['completion']):6d}  {note}")

    header = (f"{'file':<28} {'shape':<13} {'size_m':>8} {'climb_m':>9} {'rmse_m':>7} "
              f"{'points':>6}  reliable")
    if args.json:
        results = (json_fields(r) for r in results)
    return _print_results(results, args.json, row, header)


def _add_train(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "train",
        help="train the motion classifier on a dataset; writes the model and its report",
        description=(
            "Train the classifier on DIR (split by pilot), evaluate on held-out pilots and "
            "write MODEL/: model.json (settings, provenance, metrics), model.pt, model.onnx, "
            "metrics.json, learning_curves.png, confusion_matrix.png."
        ),
    )
    p.add_argument("--data", required=True, metavar="DIR", help="dataset directory")
    p.add_argument("--out", required=True, metavar="MODEL", help="model directory to write")
    p.add_argument("--epochs", type=_POSITIVE_INT, default=None,
                   help="maximum epochs (default: the training configuration's)")
    p.add_argument("--seed", type=int, default=0, help="seed of the split, weights and batches")
    p.add_argument("--quick", action="store_true", help="small network, 240 motions, 4 epochs")
    p.add_argument("--max-motions", type=_POSITIVE_INT, default=None,
                   help="use at most this many motions (default: all)")
    p.add_argument("--channels", choices=["velocity", "kinematic", "geometric", "axis"],
                   default=None, help="network input channels (default: the training "
                   "configuration's; the shipped model uses axis)")
    p.add_argument("--families", nargs="+", choices=["project", "human", "autopilot"],
                   default=None, metavar="FAMILY",
                   help="train on these operator families only (project, human, autopilot; "
                        "default: every motion of DIR)")
    p.set_defaults(func=_cmd_train)


def _cmd_train(args: argparse.Namespace) -> int:
    from autocomplete3d.training.train import TrainConfig, train

    overrides: dict = {"seed": args.seed}
    if args.epochs is not None:
        overrides["epochs"] = args.epochs
    if args.max_motions is not None:
        overrides["max_motions"] = args.max_motions
    if args.channels is not None:
        overrides["channels"] = args.channels
    if args.families is not None:
        overrides["families"] = tuple(args.families)
    config = TrainConfig.quick(**overrides) if args.quick else TrainConfig(**overrides)
    train(args.data, args.out, config)
    return 0


def _add_demo(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "demo", help="a headless assisted flight: suggest, accept, complete, hover",
        description=(
            "A simulated pilot starts orbiting a primitive; the assistant recognises the "
            "motion, offers a completion, the pilot accepts (a wrong shape is rejected) and "
            "the autopilot flies the rest of the orbit, then hovers. OUT gets a plot of the "
            "flight and its logs; the report compares it with the same orbit flown manually. "
            "Exit status 1 if no completion was accepted."))
    p.add_argument("--seed", type=int, default=None,
                   help="seed of the shape, pilot and vehicle (default: demo.DEMO_SEED, a "
                        "typical flight)")
    p.add_argument("--shape", choices=["cylinder", "cone", "box"], default="box",
                   help="the primitive circled")
    p.add_argument("--out", default="out/demo", help="where the PNG and the logs go")
    p.add_argument("--vehicle", choices=["tum_simulator", "ardrone2"], default="tum_simulator",
                   help="vehicle parameters")
    p.add_argument("--model", default=None, help="classifier directory (default: shipped)")
    p.add_argument("--no-manual", action="store_true", help="skip the manual comparison flight")
    p.add_argument("--ui", action="store_true",
                   help="show the same run in the browser (fly's server; the simulated pilot "
                        "flies, keys take over); prints the report when it hovers, serves "
                        "until Ctrl-C")
    p.add_argument("--port", type=_PORT, default=8765, help="with --ui: port on 127.0.0.1")
    p.add_argument("--no-browser", action="store_true", help="with --ui: do not open a browser")
    p.set_defaults(func=_cmd_demo)


def _cmd_demo(args: argparse.Namespace) -> int:
    from autocomplete3d.demo import DEMO_SEED, run_demo

    seed = DEMO_SEED if args.seed is None else args.seed
    recogniser = None
    if args.model is not None:
        from autocomplete3d.classify.classifier import MotionClassifier
        from autocomplete3d.recognise import Recogniser

        recogniser = Recogniser(MotionClassifier.load(args.model))
    if args.ui:
        from autocomplete3d.demo import serve_demo

        serve_demo(seed=seed, shape=args.shape, out=args.out, vehicle=args.vehicle,
                   recogniser=recogniser, compare_manual=not args.no_manual, port=args.port,
                   open_browser=not args.no_browser)
        return 0
    res = run_demo(seed=seed, shape=args.shape, out=args.out, vehicle=args.vehicle,
                   recogniser=recogniser, compare_manual=not args.no_manual)
    print(res.report())
    return 0 if res.completed else 1


def _add_study(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "study",
        help="the thesis's user study (Sec. 4.4-4.5) with simulated pilots, or analyse a "
             "human study",
        description=(
            "'study --pilots N --trials T --seed S --out DIR': simulated pilots fly each "
            "trial's random shape manually and with 3D Autocomplete (counterbalanced) and "
            "DIR gets trials.csv, summary.json, report.md and PNGs. 'study analyze DIR': the "
            "same report from a human study directory (autocomplete3d.study.human). "
            "'study plan DIR --participant ID --index K': create or show a participant's "
            "trial plan."
        ),
    )
    p.add_argument("action", nargs="?", choices=["run", "analyze", "plan"], default="run",
                   help="run, analyze or plan")
    p.add_argument("dir", nargs="?", metavar="DIR", help="study directory (analyze, plan)")
    p.add_argument("--pilots", type=_POSITIVE_INT, default=14, help="simulated pilots")
    p.add_argument("--trials", type=_POSITIVE_INT, default=5,
                   help="trials per pilot (each flown twice)")
    p.add_argument("--seed", type=int, default=0, help="seed of the plans and flights")
    p.add_argument("--out", default=None, metavar="DIR", help="output directory")
    p.add_argument("--workers", type=_POSITIVE_INT, default=1, help="parallel workers")
    p.add_argument("--backend", choices=["local", "ray"], default="local",
                   help="where the trials run")
    p.add_argument("--ray-address", default=None, help="existing Ray cluster (e.g. auto)")
    p.add_argument("--model", default=None, help="classifier directory (default: shipped)")
    p.add_argument("--completion-speed-mps", type=_POSITIVE, default=None,
                   help="fixed autopilot completion speed (default: the assistant's own)")
    p.add_argument("--pilot-style", choices=["steady", "intermittent"], default="steady",
                   help="how the simulated pilots correct: continuously, near-ideal paths "
                        "(steady), or in discrete, overshooting moves with misjudged "
                        "distances (paths 1.7x their orbit); shape sizes follow, so both "
                        "cohorts fly thesis-like manual distances")
    p.add_argument("--threshold", type=_number(float, above=1 / 3, at_most=1,
                                                         rule="must be in (1/3, 1]"), default=0.8,
                   help="confidence at which a suggestion is offered (the simulated pilot "
                        "rejects a wrong one)")
    p.add_argument("--approach-share", type=_number(float, at_least=0, at_most=1,
                                                    rule="must be a share in [0, 1]"),
                   default=0.0, metavar="F",
                   help="share of the trials whose flights take off, hover or fly to the "
                        "object first (both conditions the same approach; default 0: every "
                        "flight starts on the orbit)")
    p.add_argument("--independent-noise", action="store_true",
                   help="give each condition of a trial its own flight seed (default: the "
                        "same seed, so the conditions differ only by the assistant)")
    p.add_argument("--no-round-offers", action="store_true",
                   help="no round-orbit offers (the better of the cylinder and cone fits "
                        "while the recogniser cannot tell the two apart)")
    p.add_argument("--no-scene-axis", action="store_true",
                   help="fit about a free axis and centre (tilt prior on the vertical) even "
                        "though the scene knows the circled object (an ablation)")
    p.add_argument("--offer-unreliable", action="store_true",
                   help="also offer completions whose fit is flagged unreliable (an "
                        "ablation: by default they are refused)")
    centre = p.add_mutually_exclusive_group()
    centre.add_argument("--scene-centre", type=_POSITIVE, default=None, metavar="SIGMA_M",
                        help="prior sigma (m) holding the fit's axis line near the circled "
                             "object's axis line, which the scene knows (default 0.1, "
                             "geometry.fit.KNOWN_CENTRE_PRIOR_M)")
    centre.add_argument("--no-scene-centre", action="store_true",
                        help="the orbit's centre from the partial motion alone, the axis still "
                             "the object's (an ablation)")
    p.add_argument("--participant", default=None, help="participant id (plan)")
    p.add_argument("--index", type=_NON_NEGATIVE_INT, default=None,
                   help="participant's 0-based index (plan)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_study)


def _cmd_study(args: argparse.Namespace) -> int:
    import shlex

    def command(*parts) -> str:  # the canonical command line that redoes this
        words = ["autocomplete3d", "study", *[str(p) for p in parts if p is not None]]
        return " ".join(shlex.quote(w) for w in words)

    if args.action == "analyze":
        from autocomplete3d.study.human import analyze

        if not args.dir:
            raise ValueError("study analyze needs the study directory: study analyze DIR")
        summary = analyze(args.dir, out=args.out, command=command(
            "analyze", args.dir, *(["--out", args.out] if args.out else [])))
        print(f"{summary['trials']} flights, {summary['pairs']} pairs analysed; report in "
              f"{args.out or args.dir + '/report'}")
        return 0
    if args.action == "plan":
        from autocomplete3d.study.human import init_study, participant_plan

        if not args.dir or args.participant is None or args.index is None:
            raise ValueError("study plan needs DIR --participant ID --index K")
        init_study(args.dir, seed=args.seed, n_trials=args.trials)
        for s in participant_plan(args.dir, args.participant, args.index):
            print(f"trial {s.trial}: {s.shape.value:<8} first {s.order[0]:<8} "
                  f"orbit {s.task.path_length_m():5.1f} m")
        return 0
    if args.dir is not None:
        raise ValueError(f"unexpected argument {args.dir!r}; did you mean --out {args.dir}?")
    if args.out is None:
        raise ValueError("study needs --out DIR")
    from autocomplete3d.study.backends import simulate_study
    from autocomplete3d.study.plan import StudyConfig

    config = StudyConfig(n_pilots=args.pilots, n_trials=args.trials, seed=args.seed,
                         completion_speed_mps=args.completion_speed_mps,
                         pilot_style=args.pilot_style, threshold=args.threshold,
                         common_noise=not args.independent_noise,
                         round_offers=not args.no_round_offers,
                         offer_unreliable=args.offer_unreliable,
                         scene_axis=not args.no_scene_axis,
                         approach_share=args.approach_share,
                         **({"scene_centre_m": None} if args.no_scene_centre else
                            {} if args.scene_centre is None else
                            {"scene_centre_m": args.scene_centre}))
    s = simulate_study(config, args.out, workers=args.workers, backend=args.backend,
                       model=args.model, progress=not args.no_progress,
                       ray_address=args.ray_address, command=command(
                           "--pilots", args.pilots, "--trials", args.trials, "--seed", args.seed,
                           "--out", args.out, "--workers", args.workers, "--backend",
                           args.backend, *(["--model", args.model] if args.model else []),
                           *(["--completion-speed-mps", args.completion_speed_mps]
                             if args.completion_speed_mps is not None else []),
                           *(["--pilot-style", args.pilot_style]
                             if args.pilot_style != "steady" else []),
                           *(["--threshold", args.threshold] if args.threshold != 0.8 else []),
                           *(["--approach-share", f"{args.approach_share:g}"]
                             if args.approach_share > 0 else []),
                           *(["--independent-noise"] if args.independent_noise else []),
                           *(["--no-round-offers"] if args.no_round_offers else []),
                           *(["--offer-unreliable"] if args.offer_unreliable else []),
                           *(["--no-scene-axis"] if args.no_scene_axis else []),
                           *(["--no-scene-centre"] if args.no_scene_centre else []),
                           *(["--scene-centre", args.scene_centre]
                             if args.scene_centre is not None else [])))
    for metric in ("time_s", "distance_m", "smoothness_rad"):
        m = s["metrics"][metric]
        red = m["reduction"]
        print(f"{metric:<15} manual {m['manual_mean']:8.2f}  assisted {m['assisted_mean']:8.2f}  "
              f"reduction {100 * red if red is not None else float('nan'):5.1f} %  "
              f"p {m['p_value'] if m['p_value'] is not None else float('nan'):.2g}")
    if "approach" in s:
        o = s["approach"]["orbit_metrics"]
        print("orbit part only: " + ", ".join(
            f"{metric} {100 * o[metric]['reduction']:.1f} %" if o[metric]["reduction"]
            is not None else f"{metric} -" for metric in ("time_s", "distance_m",
                                                          "smoothness_rad")))
    print(f"collisions manual {s['collisions']['manual']} assisted "
          f"{s['collisions']['assisted']}; suggestion accuracy {s['suggestion_accuracy']}; "
          f"report in {args.out}/report.md")
    return 0


def _add_ros(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "ros", help="run the assistant as a ROS 1 node between the pilot and the vehicle",
        description="A rospy node (ROS 1 from Debian) that reads the pilot's command and the "
                    "vehicle's state and publishes the vehicle command, the assistant's state "
                    "and its markers; topic names are ROS private parameters (_NAME:=TOPIC).")
    p.add_argument("--preset", choices=["tum_simulator", "mavros"], default="tum_simulator",
                   help="topic names and message types: the thesis's AR.Drone in Gazebo's "
                        "tum_simulator, or PX4 / ArduPilot through MAVROS")
    p.add_argument("--rate", type=_number(float, above=0), default=50.0, metavar="HZ",
                   help="step and command rate (mavros needs >= 20)")
    p.add_argument("--scene", default=None, metavar="FILE", help="known obstacles (scene JSON)")
    p.add_argument("--model", default=None, metavar="MODEL", help="classifier directory")
    p.add_argument("--record", default=None, metavar="BAG",
                   help="bag to record (default recordings/ros-PRESET-DATE.bag)")
    p.add_argument("--no-record", action="store_true", help="do not record the session")
    p.add_argument("ros_args", nargs="*", metavar="NAME:=VALUE", help="ROS remappings, params")
    p.set_defaults(func=_cmd_ros)


def _cmd_ros(args: argparse.Namespace) -> int:
    from autocomplete3d.ros.node import default_record_path, run

    record = None if args.no_record else (args.record or default_record_path(args.preset))
    return run(args.preset, args.rate, args.scene, args.model, record, tuple(args.ros_args))


#: Registration functions, in the order shown by ``--help``.
_COMMANDS: list[Callable[[argparse._SubParsersAction], None]] = [_add_dataset, _add_predict]
_COMMANDS.append(_add_fly)
_COMMANDS.append(_add_complete)
_COMMANDS.append(_add_train)
_COMMANDS.append(_add_demo)
_COMMANDS.append(_add_study)
_COMMANDS.append(_add_ros)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="autocomplete3d",
        description="Assisted drone teleoperation: recognise, fit and complete 3D orbits.",
    )
    parser.add_argument("--version", action="version", version=f"autocomplete3d {__version__}")
    sub = parser.add_subparsers(dest="command")
    for add in _COMMANDS:
        add(sub)
    return parser


#: Optional dependencies by top-level module: the extra of pyproject.toml that installs each.
EXTRAS = {"torch": "train", "onnx": "train", "fastapi": "ui", "uvicorn": "ui",
          "starlette": "ui", "pydantic": "ui", "ray": "study"}


def _missing_extra(exc: ModuleNotFoundError) -> str | None:
    """The one-line message for a missing optional dependency, or None if it is not one."""
    top = (exc.name or "").split(".")[0]
    extra = EXTRAS.get(top)
    if extra is None:
        return None
    return (f"this command needs {top}, which the core install leaves out: "
            f"pip install -e '.[{extra}]' (or `bash scripts/test.sh`, which installs every extra)")


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "func"):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader went away (``predict ... | head``): stop quietly. Point stdout at
        # /dev/null so the interpreter's final flush does not raise again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141  # 128 + SIGPIPE, as a shell reports a process the pipe killed
    except ValueError as exc:  # bad user input: one line, no traceback
        print(f"autocomplete3d: error: {exc}", file=sys.stderr)
        return 2
    except ModuleNotFoundError as exc:  # an optional extra not installed: say which
        message = _missing_extra(exc)
        if message is None:
            raise
        print(f"autocomplete3d: error: {message}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
