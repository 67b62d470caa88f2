"""Names shared by the derivation and the run time, kept free of SymPy so that importing them is cheap."""

# the unknowns of the periodic solution eliminated by the reduced program, in the order in which
# generated/periodic.recover_unknowns returns them
RECOVERED = ("c1", "d1", "c2", "d2", "rho1", "rho2", "v1", "v2", "x_tau1", "q_tau1", "p_tau1", "p_0", "q_T", "x_T")
