"""Estimators of ``x2`` from the measured ``x1`` (issue 12, "Sensors"): the plugin interface
(:mod:`ffntsm_cli.model.estimators.base`) and the built-ins, Levant's differentiator
(:mod:`~ffntsm_cli.model.estimators.levant`) and the linear high-gain observer
(:mod:`~ffntsm_cli.model.estimators.high_gain`). Overview: docs/robustness.md#estimator-plugins.
"""
