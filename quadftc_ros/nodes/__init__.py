"""Thin rclpy nodes around the core: plant, controller, fault_injector, recorder (and the Qball
mapper). ``specs`` and ``topics`` import no rclpy; the node modules do."""
