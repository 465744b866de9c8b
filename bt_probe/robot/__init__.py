"""Where the walk meets a robot: the Backend protocol, the backend table, the Robot facade."""
