"""deploy: the user's entry — the `pega` CLI, launching colonies, progress and monitoring."""
