"""The `t4t-ar` command (`t4t_ar.cli.main`); `common` holds what the commands share, and each command group has a
module of its own (model, recordings, palettes, training, run, export, view)."""
