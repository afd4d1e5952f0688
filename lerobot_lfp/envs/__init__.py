"""The MuJoCo play desk: model, controller, oracles, scripted agents and the gymnasium env."""
