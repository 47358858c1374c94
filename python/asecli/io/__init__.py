"""File formats: case files, controller files, reference-value files."""
