"""Range-based simultaneous localisation and pursuit (spec 05 §5): trackers and the FIM MPC.

`tracker` holds the acceleration-input unicycle (5.1)-(5.5), one model for numpy and CasADi;
`mpc` holds the receding-horizon OCP of Definition 5.1, built once with CasADi and IPOPT.
"""
