"""DVC stages. These are the only modules that know paths."""
