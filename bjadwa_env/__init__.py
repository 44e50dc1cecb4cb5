"""bjadwa_env: the Gymnasium driving environment (registers the ``bjadwa/*`` ids on import)."""
