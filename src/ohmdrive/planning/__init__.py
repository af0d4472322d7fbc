"""Lane-change planning on a diamond resistance network (road, network, smoothing, path)."""
