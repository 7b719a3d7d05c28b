"""Domain messages shared by the blocks: events, pointing truth, stage state."""
