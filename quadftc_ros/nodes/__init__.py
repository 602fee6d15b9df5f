"""Thin rclpy nodes around the core: plant, controller, fault_injector, recorder (and the Qball
mapper). ``specs`` imports no rclpy; the node modules do. Topic names are in quadftc_ros.topics."""
