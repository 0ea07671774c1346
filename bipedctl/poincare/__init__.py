"""The closed-loop Poincaré map on S_{R→L} (19)-(22), its Jacobians A(ξ), B(ξ), C and
their exact sensitivities ∂A/∂ξ_k, ∂B/∂ξ_k (the paper's Ā, B̄ of (23)-(24))."""

from bipedctl.poincare.stride import FlowDiverged, PoincarePlant, StancePhase

__all__ = ["FlowDiverged", "PoincarePlant", "StancePhase"]
