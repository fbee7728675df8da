"""Episodes from outside our simulator: bring-your-own rollouts (`external`) and robomimic's
HDF5 demos (`robomimic`), each checked and converted into our stores.

May import: `pipeline.core`, `pipeline.stores`, `pipeline.chunks`."""
