# The seven shape descriptors of the object's image region (the grasp network's
# inputs, regionprops' definitions) and the region's size. header: the image's.
std_msgs/Header header
float64 centroid_x    # px, 1-based column
float64 centroid_y    # px, 1-based row from the top
float64 orientation   # degrees in [0, 180)
float64 major_axis    # px
float64 minor_axis    # px
float64 axis_ratio    # major / minor
float64 eccentricity
uint32 area           # pixels in the region
