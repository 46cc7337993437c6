intrinsics: {fx: 1500, fy: 1500, ox: 959.5, oy: 539.5, skew: 0}
image_width: 1920
image_height: 1080
