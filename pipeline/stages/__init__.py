"""DVC stages: one module per stage, each a recipe that validates its params, calls the library
and writes its outputs atomically. Paths come from pipeline/core/paths.py.

May import: every package above; never another stage."""
