"""Files: typed TOML access, the shipped data by name, writing without leaving half a file."""
