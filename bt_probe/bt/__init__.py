"""BehaviorTree.CPP v4 on py_trees: ports, node registry, XML reader, loader, exporter, drawing."""
