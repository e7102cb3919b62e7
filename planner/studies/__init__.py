"""studies layer of dmgrasp."""
