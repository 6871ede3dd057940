"""Experiment configuration: pydantic models and YAML loading with source positions."""

from ffntsm_cli.config.loader import load_experiment, validate_data

__all__ = ["load_experiment", "validate_data"]
