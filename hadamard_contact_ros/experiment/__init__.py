"""Running a node graph as separate processes: domain isolation, start order, supervision, clean stop."""
