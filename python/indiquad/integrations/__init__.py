"""Adapters to third-party simulators; each submodule imports its optional dependency lazily."""
