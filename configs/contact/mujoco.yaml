# MuJoCo contact for `bipedctl simulate --model mujoco` and `bipedctl robot export-mjcf`
# (see bipedctl/config/contact.py, MujocoContactSpec). These are MuJoCo-typical soft-contact
# settings, not the stiff ones the rigid model is closest to.
foot_radius: 0.01        # m, sphere at each point foot
time_constant: 0.004     # s, solref[0] (MuJoCo's default is 0.02)
damping_ratio: 1.0       # solref[1]
solimp: [0.9, 0.95, 0.001, 0.5, 2.0]
friction: 1.0
cone: elliptic
timestep: 0.00025        # s
integrator: implicitfast
control_period: 0.001    # s, the law is held between updates
switch_force: 0.5        # stance switches when the new foot carries half the body weight
