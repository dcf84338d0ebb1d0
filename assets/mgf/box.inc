# A unit box from the origin to (1, 1, 1), its faces outward (its base faces down, the prism
# rises from it): placed by the transform of the file that includes it.
v b0 =
	p 0 0 0
v b1 =
	p 1 0 0
v b2 =
	p 1 1 0
v b3 =
	p 0 1 0
prism b0 b3 b2 b1 1
