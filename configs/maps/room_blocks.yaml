# navsafe example map (ROS map_server format): a 20 x 12 m room with 0.2 m
# walls, a partition at x = 8 m with a 1.5 m door (y 7.0-8.5 m) and three
# blocks. 0.05 m per pixel; the map frame's origin is the room's lower-left corner.
image: room_blocks.pgm
resolution: 0.05
origin: [0.0, 0.0, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
mode: trinary
