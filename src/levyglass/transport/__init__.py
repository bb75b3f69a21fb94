"""Transport: rays and walkers through Lévy packings (paper §II, §IV)."""
