"""Speed and accuracy benchmarks (`usdfracture bench`)."""
