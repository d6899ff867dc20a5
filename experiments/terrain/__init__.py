"""The experiments of the gap / bridge / pushing scenario: basic, interference, scalability."""
