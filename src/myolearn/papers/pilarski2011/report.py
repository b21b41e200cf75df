"""The 2011 replication's report: its claims (each with the threshold used and the paper's words), its summary
tables and its printed summary (:class:`~myolearn.papers.pilarski2011.replication.Pilarski2011` calls them).

The four-raw-EMG claim (the paper: "learning systems using the four base
EMG signals also demonstrated the ability to track target joint angles", no
number given): the goal-reward learner over the four base signals "tracks"
when both joints are within 0.1 rad of their targets for at least
:data:`TRACK_MARGIN` of the test session more than an arm that never moves
(both together: on the Myo recordings a still wrist sits on its target
whenever the pose keeps it at 0, so a joint alone says little), on the run's
data, and with every participant on each participant's test session.
"""

from __future__ import annotations

from typing import Any

from ...claims import Claim
from ...report.html import PAPER_HERE_HEADING, paper_here_rows
from .data import participant_study_rows, participant_tables
from .study import study_claim, study_summary, study_tables

__all__ = [
    "PAPER_SIGMA",
    "TRACK_MARGIN",
    "INPUT_LABELS",
    "claims_2011",
    "four_emg_claim",
    "tables_2011",
    "summary_2011",
]

#: the paper's sigma at the end of human training, per activity (AX-12 units): sigma is below it
PAPER_SIGMA = {"relax": 1.0, "reach": 200.0, "retract": 400.0}
#: "tracks": both joints on target for at least this fraction of the test session more than a still arm
TRACK_MARGIN = 0.2
#: the learner's EMG input, as the tables name it
INPUT_LABELS = {"pairs": "s1, s2 (pairs)", "four": "4 base EMG signals"}


def four_emg_claim(metrics: dict[str, Any]) -> Claim | None:
    """The four-raw-EMG claim (see the module docstring), from the ``goal_four_emg`` run (or the ``goal`` run
    when the run's learners all read the four base signals); None when no run read them."""
    key = "goal_four_emg" if "goal_four_emg" in metrics else ("goal" if metrics.get("emg_input") == "four" else None)
    if key is None:
        return None
    r, base, joints = metrics[key], metrics["still_arm_test"], metrics["joints"]
    sessions = {metrics.get("participant", metrics["data"]): (r["test_both"], base["both"])}
    if "participants" in metrics:
        sessions = {
            p: (row[f"{key}_both"], row["still_arm_both"])
            for p, row in metrics["participants"]["by_participant"].items()
        }
    margins = {p: b - s for p, (b, s) in sessions.items()}
    pairs = metrics["goal"]["test_both"] if key != "goal" else None
    return Claim(
        claim="the four base EMG signals as the learner's input (not the two pairs): the goal-reward policy "
        "tracks the target joint angles on the test data"
        + (" of every participant" if "participants" in metrics else ""),
        held=all(m >= TRACK_MARGIN for m in margins.values()),
        values={
            "both": {p: b for p, (b, _) in sessions.items()},
            "still_arm_both": {p: s for p, (_, s) in sessions.items()},
            "margin": margins,
            "on_target": dict(zip(joints, r["test_on_target"], strict=True)),
            "pairs_goal_both": pairs,
            "threshold": f"both joints within 0.1 rad for at least {TRACK_MARGIN:g} of the test time more than an "
            "arm that never moves (each session)",
            "paper": "'also demonstrated the ability to track target joint angles' (no number given)",
            "here": {"both": r["test_both"], "still arm both": base["both"], "pairs' goal run both": pairs},
        },
    )


def claims_2011(metrics: dict[str, Any], study: dict[str, Any] | None) -> list[Claim]:
    """The 2011 claims from a run's ``metrics`` (:meth:`~myolearn.papers.pilarski2011.replication.Pilarski2011.analyse`)
    and its human-reward study's results (None without a study)."""
    g, h, hl, base = metrics["goal"], metrics["human"], metrics["human_long_trace"], metrics["still_arm_test"]
    joints = metrics["joints"]
    human_claim = Claim(
        claim="human reward: the learned policy tracks the targets for the majority of the "
        "evaluation period (the 'human' run's trainer)",
        held=all(v > 0.5 for v in h["test_on_target"]),
        values={
            "on_target": h["test_on_target"],
            "still_arm": base["on_target"],
            "threshold": "every joint > 0.5 of the test time within 0.1 rad",
            "paper": "the majority of the test session (no number given)",
            "here": dict(zip(joints, h["test_on_target"], strict=True)),
        },
    )
    sigma_of, sigma_from = h["sigma_by_activity"], "the 'human' run"
    if study is not None:
        human_claim = study_claim(study, joints)
        best = human_claim.values["best_plausible"]
        if best is not None:  # the run's own data: the study's first dataset
            sigma_of = study["behaviours"][next(iter(study["behaviours"]))][best]["sigma_by_activity"]
            sigma_from = f"the study's {best!r}"
    checked = {a: sigma_of[a] for a in PAPER_SIGMA if a in sigma_of}
    claims = [
        Claim(
            claim="goal reward: on the test data the joints stay within their target regions for the majority "
            "of the evaluation period",
            held=all(v > 0.5 for v in g["test_on_target"]),
            values={
                "on_target": g["test_on_target"],
                "still_arm": base["on_target"],
                "threshold": "every joint > 0.5 of the test time within 0.1 rad",
                "paper": "the majority of the evaluation period (Fig. 5; no number given)",
                "here": dict(zip(joints, g["test_on_target"], strict=True)),
            },
        ),
        human_claim,
        Claim(
            claim="sigma decreases over the course of learning (from sigma_c = 1023)",
            held=all(e < s for e, s in zip(g["sigma_end"], g["sigma_start"], strict=True)),
            values={
                "start": g["sigma_start"],
                "end": g["sigma_end"],
                "threshold": "mean sigma of the last 2000 goal-reward steps < that of the first 2000, each joint",
                "paper": "1023 at the start (sigma_c), lower at the end (Fig. 7)",
                "here": {"start": g["sigma_start"], "end": g["sigma_end"]},
            },
        ),
        Claim(
            claim="a longer human-reward trace (0.995 per step) than the paper's 0.01 changes the result "
            "(reported, not a paper claim): held means it tracks better",
            held=hl["test_both"] > h["test_both"],
            values={
                "trace_0.01_both": h["test_both"],
                "trace_0.995_both": hl["test_both"],
                "threshold": "both joints on target longer with 0.995 than with 0.01",
                "paper": "(not a paper claim: the paper uses 0.01)",
                "here": {"0.01": h["test_both"], "0.995": hl["test_both"]},
            },
        ),
        Claim(
            claim="at the end of human training sigma < 1 (relax), < 200 (reach), < 400 (retract), both joints, "
            f"AX-12 units ({sigma_from}; the activities of this data: {', '.join(checked) or 'none'})",
            held=bool(checked) and all(max(v) < PAPER_SIGMA[a] for a, v in checked.items()),
            values={
                "sigma_end": checked,
                "paper": {a: PAPER_SIGMA[a] for a in checked},
                "threshold": "the paper's bound, each joint's mean sigma over the steps of that activity in "
                "the last 60 s of training",
                "all_activities": sigma_of,
                "here": checked,
            },
        ),
    ]
    four = four_emg_claim(metrics)
    return claims + ([four] if four is not None else [])


def tables_2011(metrics: dict[str, Any], runs: dict[str, tuple]) -> list[tuple[str, list[dict[str, Any]]]]:
    """The report's tables: paper / here, each run's test on-target fractions (``runs``: run -> (reward, steps,
    trace decay, EMG input)) and the still arm's, per participant, the human-reward study."""
    joints, base = metrics["joints"], metrics["still_arm_test"]
    rows = [
        {
            "run": k,
            "EMG input": INPUT_LABELS[v[3]],
            **{f"{j}": x for j, x in zip(joints, metrics[k]["test_on_target"], strict=True)},
            "both": metrics[k]["test_both"],
            "greedy": metrics[k]["test_greedy_on_target"],
        }
        for k, v in runs.items()
    ]
    rows.append(
        {
            "run": "arm that never moves",
            "EMG input": "",
            **dict(zip(joints, base["on_target"], strict=True)),
            "both": base["both"],
            "greedy": "",
        }
    )
    return (
        [
            (PAPER_HERE_HEADING, paper_here_rows(metrics["claims"])),
            ("Fraction of test time within 0.1 rad of the target", rows),
        ]
        + participant_tables(metrics)
        + participant_study_rows(metrics)
        + study_tables(metrics)
    )


def summary_2011(metrics: dict[str, Any], runs: dict[str, tuple]) -> list[str]:
    """The printed summary: each run's and the still arm's test on-target fractions, then the study's."""
    joints, base = metrics["joints"], metrics["still_arm_test"]
    return (
        [f"{'run':18s} " + " ".join(f"{j:>15s}" for j in joints) + f" {'both':>6s}"]
        + [
            f"{k:18s} "
            + " ".join(f"{v:15.2f}" for v in metrics[k]["test_on_target"])
            + f" {metrics[k]['test_both']:6.2f}"
            for k in runs
        ]
        + [f"{'arm never moves':18s} " + " ".join(f"{v:15.2f}" for v in base["on_target"]) + f" {base['both']:6.2f}"]
        + study_summary(metrics)
    )
