"""Start one trial of a scenario on a full ROS 2 install, record it into a run folder, and end.

    ros2 launch quadftc_ros trial.launch.py scenario:=ch4_rotor_1_loss50
    ros2 launch quadftc_ros trial.launch.py scenario:=my.yaml out:=results composed:=true
    ros2 launch quadftc_ros trial.launch.py scenario:=ch4_rotor_1_loss50 params_file:=/path/p.yaml
    ros2 launch quadftc_ros trial.launch.py scenario:=flight_quad_x_rotor1_failure views:=true   # + rviz2

Every scenario setting is mapped onto the nodes' parameters (as `quadftc trial --engine ros` does);
`params_file` (optional) is applied on top. The run folder `OUT/<scenario>-<time>/` gets the
resolved scenario, the parameters, the bag, metrics.json and the figures. The plant waits for the
recorder, so the bag is complete. The launch ends when the trial ends (the recorder exits after
writing the metrics); a node that dies ends it too, with a message naming it. ``views:=true`` adds
the views node: /tf (world -> base_link) and /quadftc/markers live, for rviz2 and Foxglove (the
bag has both either way).
"""

from launch.actions import DeclareLaunchArgument, EmitEvent, LogInfo, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription


def _trial(context):
    from quadftc_ros.analysis.rundir import new_run_dir, write_resolved_scenario
    from quadftc_ros.core.scenario import load_scenario
    from quadftc_ros.nodes.graph import NODE_ORDER, node_parameters, stay_up_for_the_recorder, write_params_file

    name = LaunchConfiguration("scenario").perform(context)
    extra = LaunchConfiguration("params_file").perform(context)
    composed = LaunchConfiguration("composed").perform(context).lower() in ("true", "1", "yes")
    scenario = load_scenario(name)
    run_dir = new_run_dir(LaunchConfiguration("out").perform(context), scenario.name)
    resolved = write_resolved_scenario(scenario, run_dir / "scenario.yaml")
    params = node_parameters(scenario, resolved, run_dir / "bag", run_dir / "metrics.json")
    params["recorder"]["figures"] = True
    if not composed:
        stay_up_for_the_recorder(params)  # the shutdown when the recorder exits stops them
    params_file = str(write_params_file(params, run_dir / "params.yaml"))
    files = [params_file] + ([extra] if extra else [])
    actions = [LogInfo(msg=f"quadftc trial {scenario.name}: run folder {run_dir}")]
    if composed:
        # no name: a name given to a process renames every node in it
        nodes = [Node(package="quadftc_ros", executable="composed", parameters=files, output="screen")]
        end_on = nodes[0]
    else:
        names = [n for n in NODE_ORDER if n in params]
        nodes = [Node(package="quadftc_ros", executable=n, name=n, parameters=files, output="screen") for n in names]
        end_on = nodes[names.index("recorder")]
    actions += nodes
    if LaunchConfiguration("views").perform(context).lower() in ("true", "1", "yes"):
        # not among ``nodes``: it ends with the launch, it does not end it
        actions.append(Node(package="quadftc_ros", executable="views", name="views", parameters=files, output="screen"))
    ended = []

    def on_end(event, _ctx):
        ended.append(True)
        if event.returncode == 0:
            how = "trial ended"
        elif event.returncode == 130:  # stopped before the trial ended (Ctrl-C): metrics.json says so
            how = "trial interrupted before it ended (metrics.json says so)"
        else:
            how = f"recorder exited with code {event.returncode}"
        if event.returncode == 0:
            return [LogInfo(msg=f"{how}; run folder {run_dir}"), EmitEvent(event=Shutdown(reason=how))]
        return [LogInfo(msg=f"{how}; run folder {run_dir}"), OpaqueFunction(function=_fail, args=[how])]

    def on_death(event, _ctx):
        if ended or event.returncode == 0:
            return []  # a node that ends with its trial (code 0), or the shutdown after it
        ended.append(True)
        why = f"node {event.action.name} exited with code {event.returncode} before the trial ended"
        return [LogInfo(msg=f"{why}; see its output above"), OpaqueFunction(function=_fail, args=[why])]

    actions.append(RegisterEventHandler(OnProcessExit(target_action=end_on, on_exit=on_end)))
    for node in nodes:
        if node is not end_on:
            actions.append(RegisterEventHandler(OnProcessExit(target_action=node, on_exit=on_death)))
    return actions


def _fail(_context, reason):
    # launch's exit code is non-zero only for an error raised in it: a trial that did not end
    # (interrupted, a node dead) must not exit 0 like one that did; launch then shuts down
    raise RuntimeError(reason)


def generate_launch_description():
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                "scenario",
                default_value="ch4_rotor_1_loss50",
                description="scenario name (config/scenarios) or YAML file",
            ),
            DeclareLaunchArgument("out", default_value="runs", description="folder the run folder is made in"),
            DeclareLaunchArgument(
                "params_file", default_value="", description="parameter file applied after the scenario's ('' = none)"
            ),
            DeclareLaunchArgument(
                "composed", default_value="false", description="true: all nodes in one process (faster)"
            ),
            DeclareLaunchArgument(
                "views", default_value="false", description="true: also /tf and /quadftc/markers live (the views node)"
            ),
            OpaqueFunction(function=_trial),
        ]
    )
