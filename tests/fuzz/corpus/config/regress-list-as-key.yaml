network:
  ? [a, b]
  : 1
