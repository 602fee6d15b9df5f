"""The live view of a trial, a bag or a study member (rerun; the optional live extra), and the
standard ROS views (/tf and markers, standard.py) for rviz2 and Foxglove."""
