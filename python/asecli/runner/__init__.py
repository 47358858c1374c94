"""The case runner: case studies as cached stages, ``reproduce`` over all cases, the cache."""
