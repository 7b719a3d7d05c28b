"""Small signal blocks: test sources, arithmetic, a plant, statistics. Handy for examples and
for testing the runtime without the domain blocks."""
