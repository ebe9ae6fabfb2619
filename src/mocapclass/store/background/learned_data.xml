<?xml version='1.0' encoding='UTF-8'?>
<!DOCTYPE learned_data SYSTEM "learned_data.dtd">
<learned_data format="1">
  <motion_class name="background" cyclic="false">
    <motion_object name="background" length="87" path="background-94185feaab.motion"/>
  </motion_class>
</learned_data>
