"""Plotting and looking: bag series, CSV export, the thesis Fig 3.8 dashboard (no rclpy here).

- ``bagread.read_series(bag, ['robot_state/knee_angle', ...])``: numeric series of a bag;
- ``csvio.write_csv`` / ``read_csv``: CSV export (and its round trip);
- ``dashboard.dashboard_data(bag, robot)``: the data behind every dashboard panel;
- ``render.render_dashboard(dashboard, 'out.png')``, ``render.render_series``;
- ``live.LiveBuffer``: the buffer of ``jimi plot`` on live topics.
"""
