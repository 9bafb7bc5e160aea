# cloud
