"""The project's settings files (vehicle coefficients, run settings, Dagster instance), shipped as package
data so that an installed ``lrauv-fdd`` finds them; see `pipeline.config_files`."""
