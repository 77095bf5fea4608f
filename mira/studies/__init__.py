"""Studies built on the framework: each registers its analyses in the entry-point group
`mira.analyses` (pyproject.toml); the framework never imports them (`make lint`)."""
