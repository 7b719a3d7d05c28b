"""Running one process of a graph: engine, scheduler, edge delivery, results, the harness."""
