"""Access technologies (IEEE 802.11p, LTE), the propagation models they share and the edge relay server.

This package knows nothing of vehicles or learning: nodes are integer ids whose
positions are pushed to it. It imports only numpy, simpy, the standard library
and its own modules.
"""
