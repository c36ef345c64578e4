"""Room layouts per category (bedroom, livingroom, diningroom) and their building blocks."""
