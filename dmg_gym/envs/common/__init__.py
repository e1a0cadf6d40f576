"""What both envs share: the MjSpec scene env base, object cache, contacts, poses, volumes."""
