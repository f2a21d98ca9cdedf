"""gpr_common: configs, errors and the ROS node kit shared by every gpr-loc node."""
