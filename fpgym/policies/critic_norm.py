"""SB3 SAC and TD3 policies whose critics normalise every hidden layer (LayerNorm), for the residual learner's
``norm`` and ``gated`` recipes (:data:`fpgym.residual.defaults.RECIPES`; ResFiT 2025 and DAWN use it to keep the
Q estimates of an off-policy learner bounded on data from one base policy).

The actor is SB3's own, so a run's deployed network is the plain ``MlpPolicy`` actor; a run records which policy
class it was (:data:`POLICY_NAME` in ``run.json``'s ``network``) and :func:`fpgym.policies.saved_run.build_policy`
rebuilds it from this module, by name (a run file names a class of this table; it never carries code).

Imports torch and stable-baselines3 (the ``train`` extra): imported only where a run is built or trained.
"""

from __future__ import annotations

from typing import Any

from stable_baselines3.common.policies import ContinuousCritic
from stable_baselines3.sac.policies import SACPolicy
from stable_baselines3.td3.policies import TD3Policy
from torch import nn

POLICY_NAME = "LayerNormCriticPolicy"
"""The name a run records for these policies (``run.json``'s ``network.policy``)."""


class LayerNormCritic(ContinuousCritic):
    """SB3's ``ContinuousCritic`` with ``Linear → LayerNorm → activation`` for each hidden layer of each Q network
    (the output layer stays linear)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        net_arch = kwargs["net_arch"] if "net_arch" in kwargs else args[2]
        activation_fn = kwargs.get("activation_fn", nn.ReLU)
        first = self.q_networks[0][0]
        self.q_networks = []
        for idx in range(self.n_critics):
            layers: list[nn.Module] = []
            width_in = first.in_features
            for width in net_arch:
                layers += [nn.Linear(width_in, width), nn.LayerNorm(width), activation_fn()]
                width_in = width
            layers.append(nn.Linear(width_in, 1))
            q_net = nn.Sequential(*layers)
            self.add_module(f"qf{idx}", q_net)  # replaces SB3's plain network of that name
            self.q_networks.append(q_net)


class LayerNormSACPolicy(SACPolicy):
    """SB3's SAC ``MlpPolicy`` with :class:`LayerNormCritic` critics."""

    def make_critic(self, features_extractor: Any = None) -> ContinuousCritic:
        kwargs = self._update_features_extractor(self.critic_kwargs, features_extractor)
        return LayerNormCritic(**kwargs).to(self.device)


class LayerNormTD3Policy(TD3Policy):
    """SB3's TD3 ``MlpPolicy`` with :class:`LayerNormCritic` critics."""

    def make_critic(self, features_extractor: Any = None) -> ContinuousCritic:
        kwargs = self._update_features_extractor(self.critic_kwargs, features_extractor)
        return LayerNormCritic(**kwargs).to(self.device)


POLICIES: dict[str, type] = {"sac": LayerNormSACPolicy, "td3": LayerNormTD3Policy}
"""The LayerNorm-critic policy class per algorithm (PPO has no Q critic)."""
