"""model layer of dmgrasp."""
