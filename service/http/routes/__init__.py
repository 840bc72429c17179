"""One router per resource."""

from service.http.routes import dqn, feedback, health, openrlhf, reward, simulate, tasks, viewer

ROUTERS = (
    simulate.router, reward.router, feedback.router, dqn.router, tasks.router, openrlhf.router, health.router,
    viewer.router,
)

__all__ = ["ROUTERS"]
