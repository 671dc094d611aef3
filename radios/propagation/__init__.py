"""Propagation models shared by every radio: path loss (`pathloss`), fading and shadowing (`fading`), composed as
an ordered chain of linear power gains (`chain`)."""
