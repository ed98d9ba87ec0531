"""Analysis along simulated trajectories: metrics and the Lyapunov function of Theorem 1."""

from ndob.analysis.lyapunov import lyapunov, lyapunov_rate_eq15
from ndob.analysis.metrics import JointMetrics, compute_metrics

__all__ = ["JointMetrics", "compute_metrics", "lyapunov", "lyapunov_rate_eq15"]
