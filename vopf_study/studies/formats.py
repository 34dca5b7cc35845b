"""The formats of the files a study run writes, by name and version (docs/studies.md)."""

PARETO_FORMAT = "vopf-pareto/1"  # pareto.json: per robot, per step level, the Pareto set
