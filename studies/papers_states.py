"""What the papers say about the states of neutral rods at the reduced study's grid points."""

#: what the papers say about neutral rods at (alpha, phi): (state, source, how stated).
#: Paper II (J. Chem. Phys. 155, 134904; thesis L8369-L8613) with the extended MPCD rule.
#: E = stated explicitly, I = inferred from a general statement.
PAPERS = {
    (1.75, 0.10): ("disordered", "below alpha_min ~ 2 disordered at all densities (L8379-L8381)", "I"),
    (1.75, 0.40): ("disordered", "below alpha_min ~ 2 disordered at all densities (L8379-L8381)", "I"),
    (1.75, 0.60): ("disordered", "below alpha_min ~ 2 disordered at all densities (L8379-L8381)", "I"),
    (1.75, 0.77): ("disordered", "below alpha_min ~ 2 disordered at all densities (L8379-L8381)", "I"),
    (2.50, 0.40): ("dynamic swarms", "dynamic swarms with extended MPCD; with traditional MPCD the "
                   "collision clusters stay small and dissolve (L8308-L8317, L8364)", "E"),
    (3.25, 0.10): ("disordered", "narrow P(phi_loc), small collision groups (L8450-L8455)", "E"),
    (3.25, 0.40): ("dynamic swarms", "bimodal P(phi_loc), clusters well below N (L8464-L8477)", "E"),
    (3.25, 0.60): ("single swarm", "one stable swarm, P(phi_loc) peaked near 1 (L8478-L8499)", "E"),
    (3.25, 0.77): ("jammed cluster", "jammed, not entirely stable at alpha = 3.25 (L8591-L8604)", "E"),
}
