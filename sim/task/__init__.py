"""The learning task: the env's settings (``EnvConfig``), the Gymnasium env, its observations and
action heads, its registration and the rollout of one episode with a controller."""
