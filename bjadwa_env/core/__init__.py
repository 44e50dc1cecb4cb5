"""The world model: pymunk physics, traffic behaviours, geometry/sensors, reference path, rewards."""
