"""Multi-process runs: the supervisor, its workers, restarts and hang detection."""
