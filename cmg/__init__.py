"""cmg package."""
