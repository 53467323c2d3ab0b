"""warpwalk's Warp code (installed as ``warpwalk.kernels``): spatial algebra, joint models,
tree passes (kinematics, RNEA, CRBA, ABA), contacts, and the step kernels. No host logic."""
