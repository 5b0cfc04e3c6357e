<?xml version="1.0"?>
<package format="2">
  <name>gest_drake</name>
  <version>0.1.0</version>
  <description>Models of gest-drake: the imitator arm and the human demonstrator.</description>
  <maintainer email="dev@gest-drake.invalid">gest-drake developers</maintainer>
  <license>Apache-2.0</license>
</package>
