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


#: what paper IV (Soft Matter 18, 6179 (2022); thesis L9646-L10420) says about pusher (chi < 0)
#: and puller (chi > 0) rods at the chi study's grid points, keyed (alpha, phi, chi), plus the
#: neutral point of the chi study (paper II). Same fields as PAPERS. The seed text drops the minus
#: sign of chi ("w=0.5" for a pusher); the sign is read from the sentence ("pusher strength").
PAPERS_CHI = {
    (1.75, 0.60, -1.0): ("turbulent", "dense pushers at alpha 1.75, 2.5, 3.25 are turbulent, E(k) maximum "
                         "near 0.2 k_c, slope -1.9 below it at alpha 1.75 (L9938-L9960); the area fraction "
                         "is not stated", "I"),
    (1.75, 0.77, -1.0): ("turbulent", "as at phi 0.6 (L9938-L9960); with rising phi a dynamic cluster "
                         "follows at medium alpha (L10393-L10396), so this point may be either", "I"),
    (3.25, 0.60, -1.0): ("turbulent", "C_v +, -, + beyond twice the first zero, two cascades "
                         "(fig. 4, L9900-L9906)", "E"),
    (3.25, 0.60, 0.0): ("single swarm", "one stable swarm, P(phi_loc) peaked near 1 (paper II, L8478-L8499)", "E"),
    (3.25, 0.20, -1.0): ("disordered", "at phi 0.2 pushers are only disordered (L10225-L10226)", "E"),
    (3.25, 0.20, 0.25): ("swarming", "weak pullers (chi 0.25) already swarm at phi 0.2 (L10213-L10217)", "E"),
    (3.25, 0.20, 1.0): ("swarming", "pullers swarm down to phi 0.2, the disordered state replaced "
                        "(L10044-L10050, L10213-L10217)", "E"),
    (3.25, 0.40, -1.0): ("disordered", "chi -1 at phi 0.4 and 0.5: disordered, C_v approaches zero from "
                         "below (L9906-L9911)", "E"),
    (3.25, 0.40, -0.5): ("turbulent", "the chi -0.5 system at phi 0.4 is turbulent by E(k) (L10227-L10231)", "E"),
    (3.25, 0.40, -0.25): ("swarming", "at phi 0.4 swarming, turbulent, disordered with increasing pusher "
                          "strength (L10227-L10229)", "I"),
    (3.25, 0.77, -1.0): ("dynamic cluster", "chi -1 at phi 0.77: dynamic cluster, C_v the longest-ranged "
                         "(L9911-L9915)", "E"),
    (3.25, 0.77, 1.0): ("jammed cluster", "the pusher flow destabilises the jammed cluster of neutral and "
                        "puller rods at phi 0.77 (L10249-L10252); dense pullers at alpha 3.25: a jam "
                        "interrupted by occasional rearrangements, C_e decaying slowly (L10197-L10201)", "E"),
    (2.50, 0.20, 1.0): ("swarming", "the disordered state of pullers is replaced by swarming down to "
                        "phi 0.2 (L10044-L10050)", "E"),
    (2.50, 0.77, 1.0): ("dynamic cluster", "dense pullers at alpha 1.75 and 2.5: dynamic clusters, fast "
                        "exponential C_e decay (L10202-L10206)", "E"),
}
