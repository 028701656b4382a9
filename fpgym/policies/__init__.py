"""What a policy is, by name or by file: the layer between the experts and the wrappers.

* :mod:`fpgym.policies.registry` — the one table of policy names and policy-file kinds (:data:`REGISTRY`): how to
  build each, the robot interface and tasks it applies to, the sensor it needs, whether it is a classical
  controller of the protocol's strongest-classical column.
* :mod:`fpgym.policies.saved_run` — a saved run's folder (``run.json`` vouching for ``policy.pt``, ``obs_norm.npz``
  and SB3's ``model.zip``): its record, the policy that acts as it was trained (loaded without unpickling), the
  atomic write and the lock.
* :mod:`fpgym.policies.bc_policy` — a behaviour-cloned policy, a NumPy MLP in one ``.npz``.
* :mod:`fpgym.residual.observation` — the policy observation (the env's, the expert's signals, task-frame errors,
  history), the residual wrapper's and the datasets' one build, and a policy that acts on it with its expert riding
  along.

It sits below :mod:`fpgym.wrappers` because the residual wrapper takes its expert by name. Nothing here imports
torch or stable-baselines3 until a saved model is loaded.
"""
