<!-- expect line 3 "<BehaviorTree> needs an ID": a tree without an ID, beside another element of <root> (BT.CPP allows leaving ID out only for a lone tree) -->
<root BTCPP_format="4">
  <BehaviorTree>
    <GoalReached/>
  </BehaviorTree>
  <BehaviorTree ID="Other">
    <GoalReached/>
  </BehaviorTree>
</root>
