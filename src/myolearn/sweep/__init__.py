"""Sweeps: one replication over a grid of its parameters and seeds, into one Parquet table and a report.

==================  ==============================================================
module              what it does
==================  ==============================================================
:mod:`.spec`        the sweep's YAML specification, checked against the replication's configuration
:mod:`.run`         ``myolearn sweep``: plan, run (resumable), collect, report
:mod:`.pool`        the runs on a process pool or on a Ray cluster
:mod:`.table`       the Parquet table of every run's metrics
:mod:`.report`      the sweep's report: medians with intervals over seeds
==================  ==============================================================

The replication is found by name through :data:`myolearn.papers.EXPERIMENTS`.
"""
