"""RCM geometry: fulcrum and tool frames, the fulcrum effect, tip paths, RCM metrics, pivoting."""
