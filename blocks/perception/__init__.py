"""From events to the star field's translation: batching, denoising, detection, tracking,
filtering, and the open-loop evaluation against ground truth."""
