"""Loading graph files: YAML with lines, vars, blocks, parts, edges, hosts, recording; diagrams."""
