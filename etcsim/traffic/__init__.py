"""The ``traffic`` model (spec 07 §8): Poisson or scripted senders of fixed-size ``data``
messages on a graph, to verify the medium against the closed forms of random access."""
